"""From raw palm and fingertips to a steady palm and a pick request (paper 2.7 and 2.8.2).

- base.py: SignalError, the sample check, the Stage protocol (update(t_us, xyz) / reset()).
- deadzone.py: the paper's static dead zone (Table 3). lwlr.py: the paper's LWLR (eqs. 23-26), centred or
  causal. one_euro.py: Casiez et al.'s One Euro filter. outliers.py: spike rejection.
- filter_config.py: FilterConfig ([filter] in the robot TOML, one dataclass per stage's settings), apart
  from the stages so that reading a config imports none. chain.py: FilterChain, the configured stages in order.
- taps.py: taps and double taps from finger dips relative to the palm. trigger.py: TriggerConfig ([trigger])
  and PickTrigger (double tap, pinch or grab; one pick each, then a refractory time).
- paths.py, metrics.py, series.py, splice.py: labelled palm paths, the filter figures, a recording's palm as
  arrays, and a real double tap spliced from two real taps; used by the tests and `palmpick bench signal`.
- config values are read with palmpick.fields (shared by every section): every error names its field.
"""
