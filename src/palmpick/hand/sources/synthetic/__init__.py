"""The synthetic operator (operator.py) and the pieces it is made of: minimum-jerk strokes, hand noise,
the hand's geometry."""

from palmpick.hand.sources.synthetic.noise import PROFILES as NOISE_PROFILES
from palmpick.hand.sources.synthetic.operator import PAPER_BOX, SyntheticOperator, TapTruth, Truth

__all__ = ["NOISE_PROFILES", "PAPER_BOX", "SyntheticOperator", "SyntheticSource", "TapTruth", "Truth"]


def __getattr__(name: str):  # SyntheticSource imports palmpick.record: load it only when asked
    if name == "SyntheticSource":
        from palmpick.hand.sources.synthetic.source import SyntheticSource

        return SyntheticSource
    raise AttributeError(name)
