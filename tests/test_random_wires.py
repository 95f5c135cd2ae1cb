"""Random wires that each once ended unbuildable (scripts/stress_design found them): every
design must end fabricable and within yield, whatever the geometry.

- seed 2 (spatial): a template in series after a coil left a 4.8 mm straight;
- seed 7 (S-curve): three templates in series meeting at 36° and 66° junction bends;
- seed 13 (arc): a refinement box with no room in one parameter (0/0 in the optimiser's
  normalisation) made the equilibrium "fail" at its start, and all picks gave way to T0; later
  both tries left a straight of 3.5 mm (5.1 mm) at a junction no repair could space;
- seed 16 (arc, two cables): two series templates' end straights of 4.5 mm on either side of a
  46° junction bend;
and one with reachable targets whose Stage 3 fell back to straights, and bone chains (below)."""

from __future__ import annotations

import numpy as np
import pytest
from bendit.pipeline import design_spec
from random_wires import random_bones_spec, random_chain_spec, random_reachable_spec, random_spec


@pytest.mark.parametrize("seed", [2, 7, 13, 16])
def test_a_random_wire_ends_fabricable_and_within_yield(seed):
    result = design_spec(random_spec(seed))
    assert [s["name"] for s in result["stages"]] == ["input", "material", "generic", "fabricable"]
    assert result["summary"]["fabricable"], result["notes"]
    assert result["summary"]["max_stress_ratio"] <= 1.0 + 1e-3
    assert all(t["type"] != "TG" for t in result["rods"][0]["templates"])


def test_a_random_chain_of_joined_pieces_ends_fabricable_with_templates_on_several_pieces():
    result = design_spec(random_chain_spec(3))  # templates on two of its three pieces, one a coil
    assert result["summary"]["fabricable"], result["notes"]
    assert result["summary"]["max_stress_ratio"] <= 1.0 + 1e-3
    pieces = [rod["name"] for rod in result["rods"] if rod["templates"]]
    assert len(pieces) >= 2, pieces


def test_a_wire_with_tight_junctions_gets_soft_buildable_templates_not_straights():
    # Reachable seed 13 (S-curve): its slots meet at 49-58° junctions, where none of the 40 best
    # matches can end by the up-front rule (template_ends.py); two slots became straight T0s and
    # the error rose from 3.1-3.9 mm (generic) to 34 mm. The matches that rule lets through
    # score 0.35-0.52 against 0.10-0.20 and ended at 10.5-19 mm over Newton variants; the best
    # matches, left to the repairs after refining, build and end at 5.7 mm.
    result = design_spec(random_reachable_spec(13))
    assert result["summary"]["fabricable"], result["notes"]
    assert result["summary"]["max_stress_ratio"] <= 1.0 + 1e-3
    assert all(t["type"] not in ("T0", "TG") for t in result["rods"][0]["templates"])
    input_, *_, fabricable = result["stages"]
    assert fabricable["error_max"] < 0.2 * input_["error_max"]



@pytest.mark.parametrize("seed", [30, 32])
def test_a_bone_chain_ends_fabricable_with_no_template_across_a_corner(seed):
    # One wire bent like a bone chain: both had ended with a straight under d_min next to a
    # joint's corner (6.5 and 4.0 mm; on seed 32 a join of two close bends had made it).
    spec = random_bones_spec(seed)
    result = design_spec(spec)
    assert result["summary"]["fabricable"], result["notes"]
    assert result["summary"]["max_stress_ratio"] <= 1.0 + 1e-3
    bones = np.linalg.norm(np.diff(np.asarray(spec["rods"][0]["points"]), axis=0), axis=1)
    joints, total = np.cumsum(bones)[:-1], float(bones.sum())
    for region in result["rods"][0]["regions"]:
        inside = (region["s_start"] * total + 1e-9 < joints) & (joints < region["s_end"] * total - 1e-9)
        assert not inside.any(), (region, joints)
