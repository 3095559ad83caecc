"""The SDH and parallel-jaw MJCFs and the gripper contract (load_gripper and its error messages)."""

from __future__ import annotations

import shutil
from pathlib import Path

import mujoco
import numpy as np
import pytest

from quatgrasp.errors import InputError
from quatgrasp.resources import model_path
from quatgrasp.sim import load_gripper

SDH_XML = model_path("sdh/sdh.xml")


@pytest.fixture(scope="module")
def sdh_model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(SDH_XML))


def test_sdh_masses_joints_and_torque_limits_follow_the_datasheet(sdh_model):
    m = sdh_model
    assert m.body_subtreemass[m.body("sdh_palm").id] == pytest.approx(1.95, abs=1e-9)
    assert m.body_mass[m.body("finger2_proximal").id] == pytest.approx(0.167)
    assert m.body_mass[m.body("finger2_distal").id] == pytest.approx(0.093)
    hinges = [m.joint(j).name for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
    assert len(hinges) == 8 and m.nu == 7 and m.neq == 1
    limits = {m.actuator(i).name: m.actuator_forcerange[i, 1] for i in range(m.nu)}
    assert limits["finger2_proximal"] == pytest.approx(2.1) and limits["knuckle"] == pytest.approx(2.1)
    assert limits["thumb_distal"] == pytest.approx(1.4) and limits["finger3_distal"] == pytest.approx(1.4)
    assert np.allclose(m.jnt_range[m.joint("knuckle").id], [0.0, 1.571])
    assert np.allclose(m.jnt_range[m.joint("finger2_proximal").id], [-1.571, 1.571])


def test_sdh_visual_and_collision_geoms_are_separated(sdh_model):
    m = sdh_model
    collides = (m.geom_contype != 0) | (m.geom_conaffinity != 0)
    assert set(m.geom_group[collides]) == {3}
    assert set(m.geom_group[~collides]) == {2}
    pad = m.geom("finger2_pad").id
    assert m.geom_friction[pad, 0] == pytest.approx(1.0) and m.geom_condim[pad] == 6
    assert m.geom_friction[m.geom("finger2_proximal").id, 0] == pytest.approx(0.4)


def test_finger_bases_sit_on_the_documented_circle(sdh_model):
    m = sdh_model
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    bases = np.array([d.body(b).xpos for b in ("thumb_knuckle", "finger2_knuckle", "finger3_knuckle")])
    assert np.allclose(np.linalg.norm(bases[:, :2], axis=1), 0.0381, atol=2e-4)
    assert np.allclose(bases[:, 2], 0.0745)


def test_mirrored_knuckle_follows_the_driven_one(sdh_model):
    m = sdh_model
    d = mujoco.MjData(m)
    d.ctrl[m.actuator("knuckle").id] = 1.2
    mujoco.mj_step(m, d, nstep=1000)
    knuckle = d.qpos[m.jnt_qposadr[m.joint("knuckle").id]]
    mirror = d.qpos[m.jnt_qposadr[m.joint("knuckle_mirror").id]]
    assert knuckle == pytest.approx(1.2, abs=0.02) and mirror == pytest.approx(knuckle, abs=1e-3)
    # mirrored: fingers 2 and 3 stay symmetric about the flange's xz plane
    p2, p3 = d.geom("finger2_pad").xpos, d.geom("finger3_pad").xpos
    assert np.allclose(p2 * [1, -1, 1], p3, atol=1e-3)


def test_par_tcp_is_where_the_closing_pads_meet(sdh_model):
    """Known answer: the TCP site is the midpoint of fingers 2 and 3's pads at RobWork's PAR close."""
    gripper = load_gripper("sdh", "par")
    m = sdh_model
    d = mujoco.MjData(m)
    nominal = {"knuckle": 1.571, "knuckle_mirror": 1.571, "finger2_proximal": 0.0, "finger2_distal": 0.419,
               "finger3_proximal": 0.0, "finger3_distal": 0.419}
    for joint, value in nominal.items():
        d.qpos[m.jnt_qposadr[m.joint(joint).id]] = value
    mujoco.mj_kinematics(m, d)
    midpoint = (d.geom("finger2_pad").xpos + d.geom("finger3_pad").xpos) / 2
    assert np.allclose(gripper.tcp_local, midpoint, atol=1e-4)


@pytest.mark.parametrize("preset", ["par", "cyl", "ball"])
def test_bundled_sdh_presets_load(preset):
    gripper = load_gripper("sdh", preset)
    assert gripper.preset == preset and len(gripper.open_ctrl) == 7
    assert set(gripper.open_ctrl) == set(gripper.close_ctrl)
    assert np.allclose(gripper.palm_normal, [0, 0, 1])
    assert gripper.tcp_local[2] > 0.19  # beyond the fingers' proximal links


def test_par_closes_beyond_robwork_nominal():
    close = load_gripper("sdh", "par").close_ctrl
    assert close["finger2_proximal"] == pytest.approx(0.35) and close["finger2_distal"] == pytest.approx(0.50)


def test_parallel_jaw_loads_through_the_same_contract():
    gripper = load_gripper("parallel_jaw")
    assert gripper.open_ctrl == {"jaw": 0.0} and gripper.close_ctrl == {"jaw": 0.05}
    assert np.allclose(gripper.tcp_local, [0, 0, 0.07])


def test_a_user_path_to_the_mjcf_or_the_yaml_works(tmp_path):
    folder = tmp_path / "mygripper"
    shutil.copytree(model_path("parallel_jaw"), folder)
    assert load_gripper(folder / "parallel_jaw.xml").name == "parallel_jaw"
    assert load_gripper(folder / "gripper.yaml").name == "parallel_jaw"


def _broken_copy(tmp_path: Path, old: str, new: str, in_xml: bool = False) -> Path:
    folder = tmp_path / "jaw"
    shutil.copytree(model_path("parallel_jaw"), folder)
    target = folder / ("parallel_jaw.xml" if in_xml else "gripper.yaml")
    text = target.read_text()
    assert old in text
    target.write_text(text.replace(old, new))
    return folder / "gripper.yaml"


@pytest.mark.parametrize("old, new, in_xml, fragment", [
    ("close: {jaw: 0.05}", "close: {jaw: 0.5}", False, "presets.par.close.jaw"),
    ("close: {jaw: 0.05}", "close: {gripper: 0.05}", False, "unknown actuator"),
    ("open:  {jaw: 0.0}", "open: {}", False, "missing target"),
    ("tcp_site: tcp", "tcp_site: nowhere", False, "presets.par.tcp_site"),
    ("root_body: jaw_base", "root_body: jaw_left", False, "must have no joint"),
    ("root_body: jaw_base", "root_body: palm", False, "root_body 'palm'"),
    ("palm_normal: [0.0, 0.0, 1.0]", "palm_normal: [0, 0, 0]", False, "palm_normal"),
    ("mjcf: parallel_jaw.xml", "mjcf: missing.xml", False, "missing.xml"),
    ("presets:", "presets: [\n", False, "not valid YAML"),
    ('<site name="tcp" pos="0 0 0.07"', '<site name="tcp_elsewhere" pos="0 0 0.07"', True, "tcp_site"),
    ('<position name="jaw"', '<position name="jaw" bogus="1"', True, "MuJoCo cannot load"),
])
def test_contract_violations_name_the_field(tmp_path, old, new, in_xml, fragment):
    with pytest.raises(InputError, match=fragment):
        load_gripper(_broken_copy(tmp_path, old, new, in_xml))


def test_unknown_gripper_and_preset_are_clear():
    with pytest.raises(InputError, match="no such gripper"):
        load_gripper("robotiq_9000")
    with pytest.raises(InputError, match="unknown preset 'pinch'"):
        load_gripper("sdh", "pinch")


def test_site_must_be_fixed_in_the_flange(tmp_path):
    folder = tmp_path / "jaw"
    shutil.copytree(model_path("parallel_jaw"), folder)
    xml = folder / "parallel_jaw.xml"
    xml.write_text(xml.read_text().replace(
        '<geom class="visual" size="0.01 0.005 0.03"/>\n      </body>',
        '<geom class="visual" size="0.01 0.005 0.03"/>\n        <site name="moving"/>\n      </body>', 1))
    sidecar = folder / "gripper.yaml"
    sidecar.write_text(sidecar.read_text().replace("tcp_site: tcp", "tcp_site: moving"))
    with pytest.raises(InputError, match="must be a child of root_body"):
        load_gripper(sidecar)
