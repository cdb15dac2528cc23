"""The campaign file's errors (one line naming the file, the line and the key) and the output
folder's atomic swap."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from analysis.demo.pickplace import CampaignError, load_campaign, simulate_campaign
from analysis.demo.pickplace.simulate import simulate_run
from analysis.fsutil import OutputError
from analysis.robot import shared_model
from pickplace.common import CAMPAIGN


def _variant(tmp_path: Path, old: str, new: str) -> Path:
    text = CAMPAIGN.read_text()
    assert old in text
    path = tmp_path / "campaigns" / "c.yaml"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text.replace(old, new).replace("../robots/panda.urdf", str(CAMPAIGN.parent.parent / "robots" / "panda.urdf")))
    return path


def test_the_shipped_campaign_loads() -> None:
    camp = load_campaign(CAMPAIGN)
    assert camp.robot.urdf.resolve() == (CAMPAIGN.parent.parent / "robots" / "panda.urdf").resolve()
    assert camp.regime_keys == ("shelf",) and camp.gripper == ("panda_finger_joint1", "panda_finger_joint2")
    runs = camp.runs()
    assert len(runs) == 18 and {r.regime["shelf"] for r in runs} == {"far", "near"}


@pytest.mark.parametrize(("old", "new", "message"), [
    ("    controller.dls.onset: 0.005\n  jl_avoid:", "    controller.dls.onst: 0.005\n  jl_avoid:",
     r"c\.yaml:\d+: variants\.low_onset: variant 'low_onset' overrides 'controller\.dls\.onst', which is not a "
     r"parameter \(did you mean 'controller\.dls\.onset'\?\)"),
    ("    task.shelf: near\n    controller.dls.onset", "    task.shelf: middle\n    controller.dls.onset",
     r"variant 'low_onset_near': 'task\.shelf' must be 'far' or 'near', got 'middle'"),
    ("    gain_position: 4.0", "    gain_positon: 4.0", r"c\.yaml:\d+: base\.controller\.gain_positon: 'controller\.gain_positon' is "
     r"not a simulator parameter \(did you mean 'controller\.gain_position'\?\)"),
    ("regime_keys: [shelf]", "regime_keys: [shelve]", r"regime_keys: 'shelve' names no parameter \(did you mean 'shelf'\?\)"),
    ("  ee_frame: panda_hand_tcp", "  ee_frame: panda_hand_tpc", r"c\.yaml:\d+: robot: .*panda\.urdf: no frame named "
     r"'panda_hand_tpc' \(EE frame\) \(did you mean 'panda_hand_tcp'\?\)"),
    ("panda_joint7]", "panda_joint77]", r"robot: .*no joint named 'panda_joint77'"),
    ("simulator: pickplace", "simulator: breve", r"simulator: 'breve' is not one of pickplace"),
])
def test_campaign_errors_name_the_file_line_and_key(tmp_path: Path, old: str, new: str, message: str) -> None:
    with pytest.raises(CampaignError, match=message):
        load_campaign(_variant(tmp_path, old, new))


def test_runs_are_reproducible_and_seeds_pair_the_variants() -> None:
    camp = load_campaign(CAMPAIGN)
    robot = shared_model(camp.robot)
    near = {r.variant: r for r in camp.runs(seeds=1)}
    a = simulate_run(robot, near["incumbent_near"].params, 0, camp.gripper)
    b = simulate_run(robot, near["incumbent_near"].params, 0, camp.gripper)
    for key in a.arrays:
        np.testing.assert_array_equal(a.arrays[key], b.arrays[key], err_msg=key)
    # the same seed draws the same disturbance and noise whatever the variant: the first
    # sample, before any command differs, is measured identically
    c = simulate_run(robot, near["jl_avoid_near"].params, 0, camp.gripper)
    np.testing.assert_array_equal(a.arrays["q"][0], c.arrays["q"][0])
    d = simulate_run(robot, near["incumbent_near"].params, 1, camp.gripper)
    assert not np.array_equal(a.arrays["q"][0], d.arrays["q"][0])


def test_the_output_folder_is_swapped_in_whole(tmp_path: Path) -> None:
    out = tmp_path / "logs"
    first = simulate_campaign(CAMPAIGN, out, seeds=1, variants=["incumbent_near"], jobs=1)
    assert [p.name for p in first] == ["incumbent_near.mcap"] and sorted(p.name for p in out.iterdir()) == ["incumbent_near.mcap"]
    second = simulate_campaign(CAMPAIGN, out, seeds=1, variants=["low_onset_near"], jobs=1)
    # the whole folder is the new campaign's: the old log is gone with the old folder
    assert sorted(p.name for p in out.iterdir()) == ["low_onset_near.mcap"] == [p.name for p in second]
    assert [p.name for p in tmp_path.iterdir()] == ["logs"]  # no staging folder left behind
    (out / "notes.txt").write_text("mine")
    with pytest.raises(OutputError, match=r"logs: holds 1 entries that are not campaign logs \(e\.g\. 'notes\.txt'\)"):
        simulate_campaign(CAMPAIGN, out, seeds=1, variants=["incumbent_near"], jobs=1)
    assert (out / "notes.txt").read_text() == "mine" and (out / "low_onset_near.mcap").exists()
    with pytest.raises(CampaignError, match=r"no variant 'incumbant' \(did you mean 'incumbent'\?\)"):
        simulate_campaign(CAMPAIGN, tmp_path / "other", variants=["incumbant"])
