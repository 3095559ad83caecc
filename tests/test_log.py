"""The MCAP log: readable by the plain mcap reader, Foxglove schemas, salvage of unfinished files."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from mcap.reader import make_reader

from quatgrasp.errors import InputError
from quatgrasp.experiment.log import (CONFIG_METADATA, EVALUATION_TOPIC, POSE_TOPIC, EvaluationLog,
                                      read_evaluations)
from quatgrasp.experiment.folders import RunFolder
from quatgrasp.experiment.summary import summarize


def record(rim_index: int, iteration: int, objective: float, status: str = "success") -> dict:
    """An evaluation record with the logged keys (values chosen so float round trips are tested)."""
    return {
        "rim_index": rim_index, "rim_point": [0.0, 0.01, 0.1], "iteration": iteration,
        "quaternion": [0.5, 0.5, -0.5, 0.5], "angles": [1.0471975511965979, 0.1, 0.2],
        "cell": {"depth": 2, "lower": [0.0, 0.0, 0.0], "upper": [0.7853981633974483, 1.0, 1.0]},
        "status": status, "objective": objective, "epsilon": objective / 3, "volume": 1e-9,
        "contacts": [{"point": [0.01, 0.0, 0.1], "normal": [-1.0, 0.0, 0.0], "mu": 0.8}],
        "center": [0.0, 0.0, 0.05], "torque_scale": 12.5, "cone_edges": 8, "wall_time_s": 0.012,
        "flange_pos": [0.0, 0.0, 0.2], "flange_quat": [0.5, 0.5, -0.5, 0.5], "tcp": [0.0, 0.0, 0.1],
        "finger_joints": {"knuckle": 1.571}, "object_pos": [0.0, 0.0, 0.0], "object_quat": [1.0, 0.0, 0.0, 0.0],
    }


def test_log_is_readable_by_the_plain_reader_with_schemas_and_metadata(tmp_path: Path) -> None:
    path = tmp_path / "evaluations.mcap"
    records = [record(0, 1, 0.1 + 0.2), record(1, 1, -1.0, "collision_initially")]
    with EvaluationLog(path, {"name": "x", "optimizer": {"budget": 1}}) as log:
        for item in records:
            log.write(item)
        log.mark_complete()
    with open(path, "rb") as stream:
        reader = make_reader(stream)
        messages = list(reader.iter_messages())
        metadata = {item.name: item.metadata for item in reader.iter_metadata()}
    evaluations = [json.loads(message.data) for _, channel, message in messages if channel.topic == EVALUATION_TOPIC]
    assert evaluations == records
    poses = [(schema, json.loads(message.data)) for schema, channel, message in messages if channel.topic == POSE_TOPIC]
    assert len(poses) == 2
    schema, pose = poses[0]
    assert schema.name == "foxglove.PoseInFrame" and schema.encoding == "jsonschema"
    assert pose["pose"]["orientation"] == {"x": 0.5, "y": -0.5, "z": 0.5, "w": 0.5}
    assert pose["frame_id"] == "object"
    assert {schema.name for schema, _, _ in messages} == {"quatgrasp.Evaluation", "foxglove.PoseInFrame"}
    assert json.loads(metadata[CONFIG_METADATA]["config"]) == {"name": "x", "optimizer": {"budget": 1}}
    assert read_evaluations(path) == (records, True)


def test_closed_without_mark_is_incomplete(tmp_path: Path) -> None:
    path = tmp_path / "evaluations.mcap"
    with pytest.raises(KeyboardInterrupt):
        with EvaluationLog(path, {}) as log:
            log.write(record(0, 1, 0.5))
            raise KeyboardInterrupt
    assert read_evaluations(path) == ([record(0, 1, 0.5)], False)


def test_every_truncation_salvages_a_prefix(tmp_path: Path) -> None:
    """A killed writer leaves a torn file; whatever the cut, the complete evaluations before it survive."""
    path = tmp_path / "evaluations.mcap"
    records = [record(index % 2, index // 2 + 1, index * 0.1) for index in range(6)]
    with EvaluationLog(path, {"name": "x"}) as log:
        for item in records:
            log.write(item)
    data = path.read_bytes()
    torn = tmp_path / "torn.mcap"
    salvaged_counts = []
    for cut in range(len(data) - 1, 0, -61):
        torn.write_bytes(data[:cut])
        salvaged, complete = read_evaluations(torn)
        assert not complete
        assert salvaged == records[: len(salvaged)]
        salvaged_counts.append(len(salvaged))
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


def test_summary_picks_the_earliest_best_and_first_success(tmp_path: Path) -> None:
    resolved = {"name": "x", "optimizer": {"method": "bamsoo", "budget": 4, "seed": 3}}
    records = [record(0, 1, -1.0, "collision_initially"), record(0, 2, 0.5, "object_slipped"),
               record(0, 3, 0.7), record(0, 4, 0.7), record(1, 1, -1.0, "object_missed")]
    summary = summarize(resolved, records, [[0, 0, 0.1], [0, 0.01, 0.1], [0, 0.02, 0.1]], False, [1.0, 2.0, 0.0])
    first, second, third = summary["rim_points"]
    assert (first["best_iteration"], first["best_objective"], first["first_success"]) == (3, 0.7, 3)
    assert first["evaluations"] == 4 and first["best_grasp"]["finger_joints"] == {"knuckle": 1.571}
    assert (second["first_success"], second["status"], second["evaluations"]) == (None, "object_missed", 1)
    assert third["evaluations"] == 0 and third["best_quaternion"] is None
    assert summary["complete"] is False and summary["seed"] == 3 and summary["wall_time_s"] == 3.0
    assert summarize(resolved, records, [[0, 0, 0.1]] * 3, True, [1.0, 2.0, 0.0], elapsed_s=1.5)["wall_time_s"] == 1.5
    written = RunFolder(tmp_path).write_summary(summary)
    assert json.loads(written.read_text()) == summary
