"""The run's MCAP log: one JSON message per evaluation, per kinematic-model answer and per rim point's answer,
the gripper pose for Foxglove, the config as metadata, and with `log.scene` on, the run as a Foxglove 3-D
scene (quatgrasp.experiment.foxglove_scene). Every message's schema is generated from its record type
(`quatgrasp.records`).

Crash safety (docs/design.md, "MCAP logs"): the Python mcap writer keeps its open chunk in memory, so every
evaluation is flushed as its own chunk and the file is finished in `finally`. An unfinished file (kill -9) cannot be read
by the seeking reader; `read_evaluations` then salvages every complete chunk with the non-seeking reader.
The log is marked complete (metadata `quatgrasp.run`) only when every rim point's search ran to its end.
The config metadata also records the results version (quatgrasp.RESULTS_VERSION) the log was written by.
"""

from __future__ import annotations

import json
import math
import struct
import time
from collections.abc import Callable
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any

from mcap.exceptions import McapError
from mcap.reader import NonSeekingReader, make_reader
from mcap.writer import CompressionType, Writer

from quatgrasp import RESULTS_VERSION, __version__
from quatgrasp.errors import InputError
from quatgrasp.records import AnswerRecord, EvaluationRecord, KinematicRecord

if TYPE_CHECKING:
    from quatgrasp.experiment.foxglove_scene import FoxgloveScene

EVALUATION_TOPIC = "/quatgrasp/evaluation"
EVALUATION_SCHEMA_NAME = EvaluationRecord.SCHEMA_NAME
POSE_TOPIC = "/quatgrasp/gripper_pose"
POSE_SCHEMA_NAME = "foxglove.PoseInFrame"
KINEMATIC_TOPIC = "/quatgrasp/kinematic"
KINEMATIC_SCHEMA_NAME = KinematicRecord.SCHEMA_NAME
ANSWER_TOPIC = "/quatgrasp/answer"
ANSWER_SCHEMA_NAME = AnswerRecord.SCHEMA_NAME
CONFIG_METADATA = "quatgrasp.config"
RUN_METADATA = "quatgrasp.run"
MCAP_MAGIC = b"\x89MCAP0\r\n"
# The frame the poses are expressed in: the object's frame (z up, metres), as in quatgrasp.sim.
OBJECT_FRAME = "object"

#: The evaluation messages' JSON schema, generated from the record type.
EVALUATION_SCHEMA: dict[str, Any] = EvaluationRecord.json_schema()

# Foxglove's well-known schema (https://docs.foxglove.dev/docs/visualization/message-schemas/pose-in-frame).
_XYZ = {"type": "object", "properties": {axis: {"type": "number"} for axis in "xyz"}}
POSE_SCHEMA: dict[str, Any] = {
    "title": POSE_SCHEMA_NAME,
    "description": "A timestamped pose for an object or reference frame in 3D space",
    "type": "object",
    "properties": {
        "timestamp": {"type": "object", "properties": {"sec": {"type": "integer", "minimum": 0},
                                                        "nsec": {"type": "integer", "minimum": 0}}},
        "frame_id": {"type": "string"},
        "pose": {
            "type": "object",
            "properties": {
                "position": _XYZ,
                "orientation": {"type": "object",
                                "properties": {axis: {"type": "number"} for axis in "xyzw"}},
            },
        },
    },
}


def pose_message(record: EvaluationRecord, log_time_ns: int) -> dict[str, Any]:
    """The flange pose of an evaluation record as a foxglove.PoseInFrame."""
    position = [v if math.isfinite(v) else None for v in record.flange_pos]
    w, x, y, z = (v if math.isfinite(v) else None for v in record.flange_quat)
    return {
        "timestamp": {"sec": log_time_ns // 1_000_000_000, "nsec": log_time_ns % 1_000_000_000},
        "frame_id": OBJECT_FRAME,
        "pose": {"position": dict(zip("xyz", position)), "orientation": {"x": x, "y": y, "z": z, "w": w}},
    }


class EvaluationLog:
    """Writes `evaluations.mcap`; use as a context manager so the file is finished even on errors.

    With `scene` (or, when it is None, `log.scene: true` in the config) every evaluation also poses the
    hand in a Foxglove 3-D scene of the object, table and hand, written once when the log opens.
    """

    def __init__(self, path: Path, resolved_config: dict[str, Any], scene: FoxgloveScene | None = None) -> None:
        self.path = Path(path)
        if scene is None and (resolved_config.get("log") or {}).get("scene"):
            from quatgrasp.experiment.foxglove_scene import FoxgloveScene

            scene = FoxgloveScene.from_config(resolved_config)
        self._scene = scene
        self._stream = open(self.path, "wb")
        self._writer = Writer(self._stream, compression=CompressionType.NONE)
        self._writer.start(profile="", library=f"quatgrasp {__version__}")
        evaluation_schema = self._writer.register_schema(
            EVALUATION_SCHEMA_NAME, "jsonschema", json.dumps(EVALUATION_SCHEMA).encode())
        pose_schema = self._writer.register_schema(POSE_SCHEMA_NAME, "jsonschema", json.dumps(POSE_SCHEMA).encode())
        self._evaluation_channel = self._writer.register_channel(EVALUATION_TOPIC, "json", evaluation_schema)
        self._pose_channel = self._writer.register_channel(POSE_TOPIC, "json", pose_schema)
        answer_schema = self._writer.register_schema(
            ANSWER_SCHEMA_NAME, "jsonschema", json.dumps(AnswerRecord.json_schema()).encode())
        self._answer_channel = self._writer.register_channel(ANSWER_TOPIC, "json", answer_schema)
        kinematic_schema = self._writer.register_schema(
            KINEMATIC_SCHEMA_NAME, "jsonschema", json.dumps(KinematicRecord.json_schema()).encode())
        self._kinematic_channel = self._writer.register_channel(KINEMATIC_TOPIC, "json", kinematic_schema)
        self._writer.add_metadata(CONFIG_METADATA, {"config": json.dumps(resolved_config, sort_keys=True),
                                                    "results_version": str(RESULTS_VERSION)})
        self._sequence = 0  # every message's sequence number
        self._evaluations = 0
        if scene is not None:
            self._register_scene(scene)
        self._writer.flush()
        self._closed = False

    def _register_scene(self, scene: FoxgloveScene) -> None:
        """The scene's protobuf channels, and its object, table and hand written once."""
        from quatgrasp.experiment.foxglove_scene import SCENE_TOPIC, TRANSFORMS_TOPIC, file_descriptor_set

        channels = {}
        for topic, message_class in ((SCENE_TOPIC, scene.SceneUpdate), (TRANSFORMS_TOPIC, scene.FrameTransforms)):
            schema = self._writer.register_schema(message_class.DESCRIPTOR.full_name, "protobuf",
                                                  file_descriptor_set(message_class))
            channels[topic] = self._writer.register_channel(topic, "protobuf", schema)
        self._scene_channel, self._transforms_channel = channels[SCENE_TOPIC], channels[TRANSFORMS_TOPIC]
        log_time = time.time_ns()
        self._writer.add_message(self._scene_channel, log_time, scene.static_update(log_time), log_time, 0)

    def write(self, record: EvaluationRecord) -> None:
        """Append one evaluation record (and its gripper pose) and flush it to disk."""
        log_time = time.time_ns()
        self._sequence += 1
        self._evaluations += 1
        self._writer.add_message(self._evaluation_channel, log_time, json.dumps(record.to_dict()).encode(), log_time,
                                 self._sequence)
        pose = pose_message(record, log_time)
        self._writer.add_message(self._pose_channel, log_time, json.dumps(pose).encode(), log_time, self._sequence)
        if self._scene is not None:
            transforms, contacts = self._scene.evaluation_messages(record, log_time)
            self._writer.add_message(self._transforms_channel, log_time, transforms, log_time, self._sequence)
            self._writer.add_message(self._scene_channel, log_time, contacts, log_time, self._sequence)
        self._writer.flush()

    def write_kinematic(self, record: KinematicRecord) -> None:
        """Append one kinematic-model record (topic /quatgrasp/kinematic). It reaches the disk with the next
        evaluation or answer (or when the log closes): a killed run loses only the model's records after its
        last evaluation, which a resume computes again, and the several a search writes per simulated grasp
        share one chunk."""
        log_time = time.time_ns()
        self._sequence += 1
        self._writer.add_message(self._kinematic_channel, log_time, json.dumps(record.to_dict()).encode(), log_time,
                                 self._sequence)

    def write_answer(self, record: AnswerRecord) -> None:
        """Append one rim point's answer (schema quatgrasp.Answer) and flush it to disk."""
        log_time = time.time_ns()
        self._sequence += 1
        self._writer.add_message(self._answer_channel, log_time, json.dumps(record.to_dict()).encode(), log_time,
                                 self._sequence)
        self._writer.flush()

    def mark_complete(self) -> None:
        """Record that the run finished every rim point's budget (read back by `read_evaluations`)."""
        self._writer.add_metadata(RUN_METADATA, {"complete": "true", "evaluations": str(self._evaluations)})

    def close(self) -> None:
        """Finish the MCAP (summary, indexes, footer) and close the file; safe to call twice."""
        if self._closed:
            return
        self._closed = True
        try:
            self._writer.finish()
        finally:
            self._stream.close()

    def __enter__(self) -> EvaluationLog:
        return self

    def __exit__(self, kind: type[BaseException] | None, error: BaseException | None,
                 traceback: TracebackType | None) -> None:
        self.close()


def _finished_and_complete(path: Path) -> tuple[bool, bool]:
    """(the file is a finished MCAP, it carries the run-complete mark)."""
    try:
        with open(path, "rb") as stream:
            metadata = list(make_reader(stream).iter_metadata())
    except (McapError, EOFError, ValueError, OSError, AssertionError, KeyError, IndexError, struct.error):
        return False, False
    return True, any(item.name == RUN_METADATA and item.metadata.get("complete") == "true" for item in metadata)


def read_evaluations(path: Path) -> tuple[list[EvaluationRecord], bool]:
    """Every evaluation record in the log, in file order, and whether the run is complete.

    Works on unfinished files (a killed run): complete chunks are salvaged, the torn tail is dropped. A
    message that is not an evaluation record is an InputError naming the file and the message.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: evaluation log not found")
    with open(path, "rb") as stream:
        magic = stream.read(len(MCAP_MAGIC))
    if len(magic) < len(MCAP_MAGIC) and MCAP_MAGIC.startswith(magic):
        return [], False  # killed before the header reached the disk
    if magic != MCAP_MAGIC:
        raise InputError(f"{path}: not an MCAP file")
    finished, complete = _finished_and_complete(path)
    records = []
    for position, message in enumerate(_messages(path, EVALUATION_TOPIC, finished), start=1):
        try:
            records.append(EvaluationRecord.from_dict(message))
        except (InputError, TypeError, ValueError) as error:
            raise InputError(f"{path}: evaluation message {position} is not an evaluation record ({error})") from None
    return records, complete


def read_results_version(path: Path) -> int | None:
    """The results version the log was written by (1 for a log from before it was recorded), or None when
    the file is missing or holds no config metadata yet (killed before it reached the disk).

    Reads from the start up to the config metadata, which the writer puts first, so it works on
    unfinished files too.
    """
    path = Path(path)
    if not path.is_file():
        return None
    version = None
    with open(path, "rb") as stream:
        try:
            for item in NonSeekingReader(stream).iter_metadata():
                if item.name == CONFIG_METADATA:
                    version = item.metadata.get("results_version", "1")
                    break
        except (McapError, EOFError, ValueError, struct.error):
            return None  # torn (or foreign) before the config metadata: no results in it
    if version is None:
        return None
    if not version.isdigit() or int(version) < 1:
        raise InputError(f"{path}: results_version must be a positive integer, got {version!r}")
    return int(version)


def read_kinematic(path: Path) -> list[KinematicRecord]:
    """Every kinematic-model record in the log (topic /quatgrasp/kinematic), in file order; salvages like
    `read_evaluations`. A missing file holds none; a message that is not a kinematic record is an
    InputError naming the file."""
    return _read_records(Path(path), KINEMATIC_TOPIC, KinematicRecord.from_dict, "kinematic")


def read_answers(path: Path) -> list[AnswerRecord]:
    """Every rim point's answer in the log (topic /quatgrasp/answer), in file order; salvages like
    `read_evaluations` (an unfinished file yields its complete chunks). A missing file holds none."""
    return _read_records(Path(path), ANSWER_TOPIC, AnswerRecord.from_dict, "answer")


def _read_records(path: Path, topic: str, parse: Callable[[dict[str, Any]], Any], kind: str) -> list[Any]:
    """Every message of `topic` parsed by `parse`, in file order, salvaging an unfinished file like
    `read_evaluations`; none for a missing file; a message `parse` refuses is an InputError naming the file."""
    if not path.is_file():
        return []
    finished, _complete = _finished_and_complete(path)
    records = []
    for position, message in enumerate(_messages(path, topic, finished), start=1):
        try:
            records.append(parse(message))
        except (InputError, TypeError, ValueError) as error:
            article = "an" if kind[0] in "aeiou" else "a"
            raise InputError(f"{path}: {kind} message {position} is not {article} {kind} record ({error})") from None
    return records


def _messages(path: Path, topic: str, finished: bool) -> list[dict[str, Any]]:
    """The JSON messages of `topic` in file order. An unfinished file (a killed run) yields its complete
    chunks and drops the torn tail; in a finished file any parse error is real and raised."""
    records: list[dict[str, Any]] = []
    with open(path, "rb") as stream:
        messages = NonSeekingReader(stream).iter_messages(topics=[topic], log_time_order=False)
        try:
            for _schema, _channel, message in messages:
                records.append(json.loads(message.data))
        except Exception:  # noqa: BLE001 - a torn tail after kill -9 raises whatever the parser hits
            if finished:
                raise
    return records
