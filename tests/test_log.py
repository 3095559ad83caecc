"""The MCAP log: readable by the plain mcap reader, Foxglove schemas, salvage of unfinished files."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from quatgrasp.errors import InputError
from quatgrasp.experiment.log import (CONFIG_METADATA, EVALUATION_TOPIC, POSE_TOPIC, EvaluationLog,
                                      read_evaluations)
from quatgrasp.experiment.folders import RunFolder
from quatgrasp.experiment.summary import summarize, summarize_rim_point
from quatgrasp.records import CellRecord, ContactRecord, EvaluationRecord
from tests.record_helpers import evaluation

CELL = CellRecord(depth=2, lower=(0.0, 0.0, 0.0), upper=(0.7853981633974483, 1.0, 1.0))


def record(rim_index: int, iteration: int, epsilon: float, status: str = "success") -> EvaluationRecord:
    """An evaluation record with every logged field (an epsilon like 0.1 + 0.2 tests the float round trip)."""
    return evaluation(rim_index, iteration, status, epsilon=epsilon, cell=CELL, volume=1e-9)


def test_log_is_readable_by_the_plain_reader_with_schemas_and_metadata(tmp_path: Path) -> None:
    path = tmp_path / "evaluations.mcap"
    records = [record(0, 1, 0.1 + 0.2), record(1, 1, 0.0, "collision_initially")]
    with EvaluationLog(path, {"name": "x", "optimizer": {"budget": 1}}) as log:
        for item in records:
            log.write(item)
        log.mark_complete()
    with open(path, "rb") as stream:
        reader = make_reader(stream)
        messages = list(reader.iter_messages())
        metadata = {item.name: item.metadata for item in reader.iter_metadata()}
    evaluations = [json.loads(message.data) for _, channel, message in messages if channel.topic == EVALUATION_TOPIC]
    assert evaluations == [item.to_dict() for item in records]
    assert {"rim_index", "quaternion", "cell", "contacts", "flange_pos", "finger_joints"} <= set(evaluations[0])
    poses = [(schema, json.loads(message.data)) for schema, channel, message in messages if channel.topic == POSE_TOPIC]
    assert len(poses) == 2
    schema, pose = poses[0]
    assert schema.name == "foxglove.PoseInFrame" and schema.encoding == "jsonschema"
    assert pose["pose"]["orientation"] == {"x": 0.5, "y": -0.5, "z": 0.5, "w": 0.5}
    assert pose["frame_id"] == "object"
    assert {schema.name for schema, _, _ in messages} == {"quatgrasp.Evaluation", "foxglove.PoseInFrame"}
    evaluation_schema = next(json.loads(schema.data) for schema, _, _ in messages
                             if schema.name == "quatgrasp.Evaluation")
    assert evaluation_schema == EvaluationRecord.json_schema()  # generated from the record type
    assert set(evaluation_schema["properties"]) == set(evaluations[0]) | {"screened"}
    assert json.loads(metadata[CONFIG_METADATA]["config"]) == {"name": "x", "optimizer": {"budget": 1}}
    assert read_evaluations(path) == (records, True)


def test_closed_without_mark_is_incomplete(tmp_path: Path) -> None:
    path = tmp_path / "evaluations.mcap"
    with pytest.raises(KeyboardInterrupt):
        with EvaluationLog(path, {}) as log:
            log.write(record(0, 1, 0.5))
            raise KeyboardInterrupt
    assert read_evaluations(path) == ([record(0, 1, 0.5)], False)


def _salvaged_after_every_cut(path: Path, records: list[EvaluationRecord], step: int) -> list[int]:
    """Cut the log every `step` bytes from its end, as a killed writer would; each torn copy must salvage
    a prefix of `records` and say it is incomplete. Returns how many each cut salvaged."""
    data = path.read_bytes()
    torn = path.with_name("torn.mcap")
    counts = []
    for cut in range(len(data) - 1, 0, -step):
        torn.write_bytes(data[:cut])
        salvaged, complete = read_evaluations(torn)
        assert not complete
        assert salvaged == records[: len(salvaged)]
        counts.append(len(salvaged))
    return counts


def test_every_truncation_salvages_a_prefix(tmp_path: Path) -> None:
    """A killed writer leaves a torn file; whatever the cut, the complete evaluations before it survive."""
    path = tmp_path / "evaluations.mcap"
    records = [record(index % 2, index // 2 + 1, index * 0.1) for index in range(6)]
    with EvaluationLog(path, {"name": "x"}) as log:
        for item in records:
            log.write(item)
    salvaged_counts = _salvaged_after_every_cut(path, records, step=61)
    assert max(salvaged_counts) == len(records) and min(salvaged_counts) == 0


def test_missing_or_foreign_files_are_named(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="absent.mcap: evaluation log not found"):
        read_evaluations(tmp_path / "absent.mcap")
    (tmp_path / "notes.mcap").write_text("not a log")
    with pytest.raises(InputError, match="notes.mcap: not an MCAP file"):
        read_evaluations(tmp_path / "notes.mcap")
    (tmp_path / "empty.mcap").write_bytes(b"")
    assert read_evaluations(tmp_path / "empty.mcap") == ([], False)


def test_unfinished_writer_is_salvaged(tmp_path: Path) -> None:
    path = tmp_path / "evaluations.mcap"
    log = EvaluationLog(path, {})
    for iteration in (1, 2, 3):
        log.write(record(0, iteration, 0.1))
    assert read_evaluations(path) == ([record(0, i, 0.1) for i in (1, 2, 3)], False)
    log.close()


def test_kinematic_records_reach_the_disk_with_the_next_evaluation(tmp_path: Path) -> None:
    """The model's records share the chunk of the evaluation after them, so a salvaged log never holds an
    evaluation without the model records before it."""
    from quatgrasp.experiment.log import read_kinematic
    from quatgrasp.records import KinematicRecord

    def modelled(iteration: int) -> KinematicRecord:
        return KinematicRecord(rim_index=0, iteration=iteration, quaternion=(1.0, 0.0, 0.0, 0.0), score=1.2,
                               band="touch", fingers=1, rim_local=False, simulated=iteration == 3)

    path = tmp_path / "evaluations.mcap"
    log = EvaluationLog(path, {})
    log.write(record(0, 1, 0.1))
    for iteration in (2, 3):
        log.write_kinematic(modelled(iteration))
    assert read_kinematic(path) == []  # not yet flushed: a crash here loses them, and a resume redoes them
    log.write(record(0, 3, 0.1))
    assert [r.iteration for r in read_kinematic(path)] == [2, 3] and len(read_evaluations(path)[0]) == 2
    log.close()


def test_summary_picks_the_earliest_best_and_first_success(tmp_path: Path) -> None:
    resolved = {"name": "x", "optimizer": {"method": "bamsoo", "budget": 4, "seed": 3}}
    records = [record(0, 1, 0.0, "collision_initially"), record(0, 2, 0.5, "object_slipped"),
               record(0, 3, 0.07), record(0, 4, 0.07), record(1, 1, 0.0, "object_missed")]
    summary = summarize(resolved, records, [[0, 0, 0.1], [0, 0.01, 0.1], [0, 0.02, 0.1]], False, [1.0, 2.0, 0.0])
    first, second, third = summary.rim_points
    best_objective = records[2].objective
    assert (first.best_iteration, first.best_objective, first.first_success) == (3, best_objective, 3)
    assert first.evaluations == 4 and first.best_grasp.finger_joints == {"knuckle": 1.571}
    assert (second.first_success, second.status, second.evaluations) == (None, "object_missed", 1)
    assert third.evaluations == 0 and third.best_quaternion is None
    assert summary.complete is False and summary.seed == 3 and summary.wall_time_s == 3.0
    assert summarize(resolved, records, [[0, 0, 0.1]] * 3, True, [1.0, 2.0, 0.0], elapsed_s=1.5).wall_time_s == 1.5
    written = RunFolder(tmp_path).write_summary(summary)
    assert json.loads(written.read_text()) == summary.to_dict() and RunFolder(tmp_path).read_summary() == summary



def test_first_success_counts_simulated_grasps_not_iterations() -> None:
    """Iterations also number screened orientations and the guide's model answers (no evaluation record): the
    success at iteration 7 is the third simulated grasp."""
    screened = dict(status="collision_initially", penetration=0.002, screened=True)
    records = [evaluation(iteration=1, **screened), evaluation(iteration=2, status="object_slipped", epsilon=-0.1),
               evaluation(iteration=5, **screened), evaluation(iteration=6, status="object_dropped", epsilon=-0.2),
               evaluation(iteration=7, epsilon=0.03), evaluation(iteration=8, epsilon=0.05)]  # 3, 4: the model's
    row = summarize_rim_point(0, (0.0, 0.01, 0.1), records, 1.0, kinematic_evaluations=2)
    assert (row.first_success, row.evaluations, row.screened, row.best_iteration) == (3, 4, 2, 8)
    assert summarize_rim_point(0, None, records[:4], 1.0).first_success is None

# ------------------------------------------------------------------ the Foxglove 3-D scene (log.scene)
@pytest.fixture(scope="module")
def scene_config() -> dict:
    """The resolved config of a goblet run with the scene switched on."""
    from quatgrasp.experiment.config import Config
    from quatgrasp.objects import bundled_object

    return Config.model_validate({"name": "scene", "object": {"mesh": str(bundled_object("goblet_tall"))},
                                  "log": {"scene": True}}).resolved()


@pytest.fixture(scope="module")
def scene(scene_config: dict):
    from quatgrasp.experiment.foxglove_scene import FoxgloveScene

    return FoxgloveScene.from_config(scene_config)


SCENE_JOINTS = {"knuckle": 1.57, "knuckle_mirror": 1.57, "thumb_proximal": -0.6, "thumb_distal": 0.3,
                "finger2_proximal": 0.5, "finger2_distal": 0.2, "finger3_proximal": 0.4, "finger3_distal": 0.1}
SCENE_CONTACTS = (ContactRecord(point=(0.03, 0.0, 0.2), normal=(-1.0, 0.0, 0.0), mu=0.8),
                  ContactRecord(point=(-0.03, 0.01, 0.2), normal=(0.6, 0.8, 0.0), mu=0.8))


def scene_record(iteration: int, contacts: tuple[ContactRecord, ...] = SCENE_CONTACTS) -> EvaluationRecord:
    """An SDH evaluation with its fingers half closed and two contacts."""
    return dataclasses.replace(record(0, iteration, 0.2), finger_joints=SCENE_JOINTS, contacts=contacts)


def logged_scene(path: Path) -> dict[str, list]:
    """Every scene message of a log, decoded with the message classes built from the log's own schema
    records (their FileDescriptorSets), as Foxglove decodes protobuf channels; by topic, in order."""
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    decoded: dict[str, list] = {}
    with open(path, "rb") as stream:
        for schema, channel, message in make_reader(stream).iter_messages(log_time_order=False):
            if channel.message_encoding != "protobuf":
                continue
            assert schema.encoding == "protobuf"
            files = descriptor_pb2.FileDescriptorSet.FromString(schema.data)
            pool = descriptor_pool.DescriptorPool()
            for file in files.file:
                pool.Add(file)
            message_class = message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))
            decoded.setdefault(channel.topic, []).append((schema.name, message_class.FromString(message.data)))
    return decoded


def test_scene_messages_decode_against_foxglove_schemas_and_name_object_and_hand(
        tmp_path: Path, scene_config: dict, scene) -> None:
    from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
    from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate

    from quatgrasp.experiment.foxglove_scene import SCENE_TOPIC, TRANSFORMS_TOPIC, file_descriptor_set

    path = tmp_path / "evaluations.mcap"
    records = [scene_record(1), scene_record(2, contacts=())]
    with EvaluationLog(path, scene_config) as log:
        for item in records:
            log.write(item)
    assert read_evaluations(path)[0] == records  # the evaluations are untouched
    with open(path, "rb") as stream:
        schemas = {schema.name: schema.data for schema in make_reader(stream).get_summary().schemas.values()}
    # the logged schemas are Foxglove's published definitions, as its protobuf package holds them
    assert schemas["foxglove.SceneUpdate"] == file_descriptor_set(SceneUpdate)
    assert schemas["foxglove.FrameTransforms"] == file_descriptor_set(FrameTransforms)
    decoded = logged_scene(path)
    updates, transforms = decoded[SCENE_TOPIC], decoded[TRANSFORMS_TOPIC]
    assert {name for name, _ in updates} == {"foxglove.SceneUpdate"} and len(updates) == 1 + len(records)
    assert {name for name, _ in transforms} == {"foxglove.FrameTransforms"} and len(transforms) == len(records)
    static = {entity.id: entity for entity in updates[0][1].entities}
    hand_bodies = [scene.frame_of(body) for body in scene.hand_bodies]
    assert {"object", "table", *hand_bodies} == set(static) and len(hand_bodies) == 10
    mesh = static["object"].triangles[0]
    assert len(mesh.points) == len(scene.mesh_vertices) and len(mesh.indices) == 3 * len(scene.mesh_faces)
    assert static["object"].frame_id == "object"
    drawn = sum(len(e.cubes) + len(e.cylinders) for name, e in static.items() if name.startswith("hand/"))
    visual = int(np.sum((scene.model.geom_group == 2) & np.isin(scene.model.geom_bodyid, scene.hand_bodies)))
    assert drawn == visual > 10  # every visual geom of the SDH (boxes and cylinders) is drawn
    assert all(c.bottom_scale == 1.0 and c.top_scale == 1.0 for e in static.values() for c in e.cylinders)
    for (_, frames), item in zip(transforms, records):
        children = [t.child_frame_id for t in frames.transforms]
        assert sorted(children) == sorted(hand_bodies)
        root = frames.transforms[0]
        assert root.parent_frame_id == "object"
        assert (root.translation.x, root.translation.y, root.translation.z) == item.flange_pos
        w, x, y, z = item.flange_quat
        assert [root.rotation.x, root.rotation.y, root.rotation.z, root.rotation.w] == [x, y, z, w]
    contacts = [update.entities[0] for _, update in updates[1:]]
    assert [entity.id for entity in contacts] == ["contacts", "contacts"]
    assert [len(entity.arrows) for entity in contacts] == [2, 0]  # the second update clears the arrows
    assert {kv.key: kv.value for kv in contacts[0].metadata}["iteration"] == "1"
    for arrow, contact in zip(contacts[0].arrows, records[0].contacts):
        q = arrow.pose.orientation
        along = np.array([1 - 2 * (q.y**2 + q.z**2), 2 * (q.x * q.y + q.w * q.z), 2 * (q.x * q.z - q.w * q.y)])
        tail = np.array([arrow.pose.position.x, arrow.pose.position.y, arrow.pose.position.z])
        tip = tail + (arrow.shaft_length + arrow.head_length) * along
        np.testing.assert_allclose(tip, contact.point, atol=1e-12)  # each arrow ends at its contact point
        np.testing.assert_allclose(along, np.array(contact.normal) / np.linalg.norm(contact.normal),
                                   atol=1e-12)  # pointing into the object


def _compose(position: np.ndarray, xyzw: np.ndarray, point: np.ndarray) -> np.ndarray:
    """`point` moved by the pose (position, quaternion x, y, z, w)."""
    import mujoco

    rotation = np.zeros(9)
    mujoco.mju_quat2Mat(rotation, np.array([xyzw[3], *xyzw[:3]]))
    return rotation.reshape(3, 3) @ point + position


def test_scene_poses_the_hand_where_the_simulator_has_it(scene_config: dict, scene) -> None:
    """Every hand geom placed through the logged frames lands where MuJoCo has it for that evaluation:
    the flange pose and finger joints of a real simulated grasp, replayed by the simulator."""
    from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
    from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate

    from quatgrasp.sim import GraspSimulator

    simulator = GraspSimulator.from_config(scene_config)
    rim_point = np.array([0.030212156, -0.012514285, 0.209908247])
    quaternion = np.array([0.33390841, -0.35649327, 0.54342231, 0.68272242])
    result = simulator.evaluate(rim_point, quaternion)
    assert result.status == "success"
    data = simulator.final_state(rim_point, quaternion, stage="closed")
    item = EvaluationRecord.from_result(0, rim_point, 1, quaternion, result)
    frames = FrameTransforms.FromString(scene.evaluation_messages(item, 0)[0])
    poses = {t.child_frame_id: (np.array([t.translation.x, t.translation.y, t.translation.z]),
                                np.array([t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w]))
             for t in frames.transforms}
    root = scene.frame_of(scene.hand_root)
    static = {e.id: e for e in SceneUpdate.FromString(scene.static_update(0)).entities}
    # the simulator's world is the object frame moved to the object's rest pose
    rest = simulator.final_state(rim_point, quaternion, stage="initial").qpos[simulator.index.object_qpos:][:7]
    rest_rotation = np.zeros(9)
    import mujoco

    mujoco.mju_quat2Mat(rest_rotation, rest[3:])
    checked = 0
    for geom in np.flatnonzero(simulator.model.geom_group == 2):
        body = int(simulator.model.geom_bodyid[geom])
        frame = scene.frame_of(body)
        primitive = [p for p in (*static[frame].cubes, *static[frame].cylinders)
                     if np.allclose([p.pose.position.x, p.pose.position.y, p.pose.position.z],
                                    simulator.model.geom_pos[geom])]
        assert primitive, f"geom {geom} of {frame} is drawn"
        local = simulator.model.geom_pos[geom]
        in_root = local if frame == root else _compose(*poses[frame], local)
        logged = _compose(*poses[root], in_root)
        simulated = rest_rotation.reshape(3, 3).T @ (data.geom_xpos[geom] - rest[:3])
        np.testing.assert_allclose(logged, simulated, atol=2e-3)  # the weld holds the flange within mm
        checked += 1
    assert checked > 10


def test_scene_log_is_crash_safe(tmp_path: Path, scene_config: dict, scene) -> None:
    """Cut anywhere, a log with the scene still salvages a prefix of its evaluations."""
    path = tmp_path / "evaluations.mcap"
    records = [scene_record(iteration) for iteration in range(1, 5)]
    with EvaluationLog(path, scene_config, scene=scene) as log:
        for item in records:
            log.write(item)
    counts = _salvaged_after_every_cut(path, records, step=997)
    assert max(counts) == len(records) and min(counts) == 0


def test_scene_is_off_by_default(tmp_path: Path, scene_config: dict) -> None:
    from quatgrasp.experiment.config import Config

    default = Config.model_validate({"name": "x", "object": {"mesh": scene_config["object"]["mesh"]}}).resolved()
    assert default["log"] == {"scene": False}
    path = tmp_path / "evaluations.mcap"
    with EvaluationLog(path, default) as log:
        log.write(scene_record(1))
    assert logged_scene(path) == {}
