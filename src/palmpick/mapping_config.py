"""The [mapping] section: the interaction box and the working sector ring it maps onto (eq. 28; mapping.py
has the mapping itself and the reading of the printed equation).

Apart from the mapping so that reading a robot config does not build the hand frame's classes.
"""

from __future__ import annotations

from dataclasses import dataclass

from palmpick.errors import ConfigError
from palmpick.fields import boolean, number, reject_unknown, table, vector

# The Leap service's interactionBox in every v6 recording (../shared/data/leap/README.md): x, y, z widths.
DEVICE_BOX_CENTER_MM = (0.0, 200.0, 0.0)
DEVICE_BOX_SIZE_MM = (235.247, 235.247, 147.751)


@dataclass(frozen=True)
class MappingConfig:
    box_center_mm: tuple[float, float, float] = DEVICE_BOX_CENTER_MM
    box_size_mm: tuple[float, float, float] = DEVICE_BOX_SIZE_MM
    use_device_box: bool = True  # the frame's own interactionBox wins over the configured one
    theta_start_deg: float = 150.0  # at the box's left (x = cx - w/2)
    theta_end_deg: float = 30.0  # at its right
    r_far_m: float = 0.44  # at the far side of the box (z = cz - d/2, away from the operator)
    r_near_m: float = 0.24  # toward the operator
    z_bottom_m: float = -0.09
    z_top_m: float = 0.27

    def __post_init__(self) -> None:
        vector(self.box_center_mm, "mapping.box_center_mm")
        vector(self.box_size_mm, "mapping.box_size_mm", positive=True)
        boolean(self.use_device_box, "mapping.use_device_box")
        for name in ("theta_start_deg", "theta_end_deg"):
            number(getattr(self, name), f"mapping.{name}", lo=0.0, hi=180.0)
        if self.theta_start_deg == self.theta_end_deg:
            raise ConfigError("mapping.theta_end_deg", "must differ from theta_start_deg")
        number(self.r_near_m, "mapping.r_near_m", lo=0.0, lo_open=True)
        number(self.r_far_m, "mapping.r_far_m", lo=0.0, lo_open=True)
        if self.r_far_m <= self.r_near_m:
            raise ConfigError("mapping.r_far_m", f"must exceed r_near_m {self.r_near_m}, got {self.r_far_m}")
        number(self.z_bottom_m, "mapping.z_bottom_m")
        number(self.z_top_m, "mapping.z_top_m")
        if self.z_top_m <= self.z_bottom_m:
            raise ConfigError(
                "mapping.z_top_m", f"must exceed z_bottom_m {self.z_bottom_m}, got {self.z_top_m}"
            )

    @classmethod
    def from_dict(cls, raw: object, field_name: str = "mapping") -> MappingConfig:
        raw = dict(table(raw, field_name))
        if "clamp_margin_mm" in raw:
            # It once set a flag nothing acted on, beside the margin the safety layer does hold by: two
            # numbers for one quantity, free to disagree. A config that still names it is told where it went.
            raise ConfigError(
                f"{field_name}.clamp_margin_mm",
                "the hold margin outside the interaction box is [safety] hand_margin_mm (the safety layer holds"
                " the arm, the mapping only clamps): set it there and remove this key",
            )
        reject_unknown(raw, set(cls.__dataclass_fields__), field_name)
        for key in ("box_center_mm", "box_size_mm"):
            if key in raw:
                raw[key] = vector(raw[key], f"{field_name}.{key}", positive=key == "box_size_mm")
        return cls(**raw)
