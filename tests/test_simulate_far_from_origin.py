"""A wire bends the same wherever it is: far out, the positions' round-off (eps |x|) must not
keep Newton from converging (spec positions may lie up to 1000 m out)."""

from __future__ import annotations

import pytest
from bendit.pipeline import simulate_spec
from bendit.spec import normalize_spec

MATERIAL = {"youngs_modulus": 2.09e11, "shear_modulus": 8e10, "yield_strength": 1.6e9, "density": 7850,
            "radius": 0.0005}


def _tip_deflection(offset: float) -> tuple[str, float]:
    spec = normalize_spec({
        "bendit_spec": 1, "material": MATERIAL,
        "rods": [{"name": "w", "points": [[offset] * 3, [offset + 0.1, offset, offset]]}],
        "supports": [{"rod": "w", "s": 0.0, "type": "clamp"}],
        "loads": [{"rod": "w", "s": 1.0, "force": [0.0, 0.0, -1e-3]}],  # a light load: 32 µm
        "markers": [{"name": "tip", "rod": "w", "s": 1.0}], "poses": [{"name": "p"}]})
    result = simulate_spec(spec)
    return result["status"], result["poses"][0]["markers"]["tip"][2] - offset


@pytest.mark.parametrize("offset", [700.0, -999.0, 999.9])
def test_a_cantilever_far_out_bends_as_it_does_at_the_origin(offset):
    status, deflection = _tip_deflection(offset)
    reference_status, reference = _tip_deflection(0.0)
    assert reference_status == status == "converged"
    assert deflection == pytest.approx(reference, rel=1e-6)
