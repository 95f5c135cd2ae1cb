"""Material and machine presets: spring steel wire at the radii of the paper's table."""

from __future__ import annotations

from typing import Any

SPRING_STEEL = {
    "youngs_modulus_gpa": 209.0,
    "shear_modulus_gpa": 80.0,
    "yield_strength_gpa": 1.6,
    "density": 7850.0,
    "alpha_max_deg": 120.0,
}

# Xu et al. 2018, table of bending-machine limits per wire radius.
MACHINE_BY_RADIUS = {
    "STEEL_R05": {"radius_mm": 0.5, "template_length_mm": 20.0, "h_max_mm": 40.0, "d_min_mm": 7.0},
    "STEEL_R1": {"radius_mm": 1.0, "template_length_mm": 32.0, "h_max_mm": 64.0, "d_min_mm": 11.0},
    "STEEL_R2": {"radius_mm": 2.0, "template_length_mm": 72.0, "h_max_mm": 144.0, "d_min_mm": 25.0},
}

PRESET_ITEMS = [
    ("STEEL_R05", "Spring steel r = 0.5 mm", "Template 20 mm, h_max 40 mm, d_min 7 mm"),
    ("STEEL_R1", "Spring steel r = 1 mm", "Template 32 mm, h_max 64 mm, d_min 11 mm"),
    ("STEEL_R2", "Spring steel r = 2 mm", "Template 72 mm, h_max 144 mm, d_min 25 mm"),
    ("CUSTOM", "Custom", "Keep the values as edited"),
]


def preset_values(key: str) -> dict[str, float]:
    """Every setting a preset fixes, by property name; empty for CUSTOM."""
    if key not in MACHINE_BY_RADIUS:
        return {}
    return {**SPRING_STEEL, **MACHINE_BY_RADIUS[key]}


def apply_preset(settings: Any, key: str) -> None:
    """Write a preset's values into a ``BenditSettings`` (or anything with those attributes)."""
    for name, value in preset_values(key).items():
        setattr(settings, name, value)
