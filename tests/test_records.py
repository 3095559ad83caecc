"""The typed records: outside the record module nothing reads an evaluation's fields by string key, the
best-known files on disk read into `BestKnownPoint` and write back as they are, and a damaged field is an
error naming it."""

from __future__ import annotations

import ast
import dataclasses
import json
from pathlib import Path

import pytest

from quatgrasp.errors import InputError
from quatgrasp.records import BestKnownPoint, EvaluationRecord
from tests.record_helpers import evaluation

ROOT = Path(__file__).resolve().parents[1]
#: Where the rule holds: the reports (the show command's module, report/show.py, among them) and the study.
CHECKED = ("quatgrasp/report", "quatgrasp/study")
EVALUATION_FIELDS = frozenset(item.name for item in dataclasses.fields(EvaluationRecord))
BEST_KNOWN_FILES = sorted((ROOT / "docs" / "study").rglob("best_known*.json"))


def string_key_reads(path: Path, fields: frozenset[str] = EVALUATION_FIELDS) -> list[str]:
    """Every `x["field"]`, `x.get("field")`, `x.pop("field")` and `x.setdefault("field")` in a module whose
    key is one of `fields`, as 'path:line: key' (the path from the repository's root when inside it)."""
    shown = path.relative_to(ROOT) if path.is_relative_to(ROOT) else path
    hits = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        key = None
        if isinstance(node, ast.Subscript) and isinstance(node.slice, ast.Constant):
            key = node.slice.value
        elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
              and node.func.attr in ("get", "pop", "setdefault") and node.args
              and isinstance(node.args[0], ast.Constant)):
            key = node.args[0].value
        if isinstance(key, str) and key in fields:
            hits.append(f"{shown}:{node.lineno}: {key}")
    return hits


def test_no_evaluation_field_is_read_by_string_key_outside_the_record_module():
    files = sorted(path for folder in CHECKED for path in (ROOT / folder).rglob("*.py"))
    assert ROOT / "quatgrasp" / "report" / "show.py" in files
    hits = [hit for path in files for hit in string_key_reads(path)]
    assert not hits, "read these by attribute (quatgrasp.records):\n" + "\n".join(hits)


def test_the_key_check_finds_a_planted_read(tmp_path: Path):
    planted = tmp_path / "planted.py"
    planted.write_text('def f(record, row):\n    return record["epsilon"], row.get("status"), row["run"]\n')
    assert string_key_reads(planted) == [f"{planted}:2: epsilon", f"{planted}:2: status"]


@pytest.mark.parametrize("path", BEST_KNOWN_FILES, ids=lambda path: str(path.relative_to(ROOT)))
def test_every_best_known_file_reads_and_writes_back_unchanged(path: Path):
    points = json.loads(path.read_text(encoding="utf-8"))["points"]
    assert points
    for entry in points:
        point = BestKnownPoint.from_dict(entry)
        assert point.to_dict() == entry
        assert list(point.to_dict()) == list(entry)                    # in the file's order, too


def test_a_best_known_entry_without_r_star_has_no_robust_keys():
    entry = json.loads(BEST_KNOWN_FILES[0].read_text(encoding="utf-8"))["points"][0]
    plain = {key: value for key, value in entry.items() if not key.startswith("robust_")}
    point = BestKnownPoint.from_dict(plain)
    assert point.robust_candidates is None and point.robust_local_success is None
    assert point.to_dict() == plain
    unmeasured = {**entry, "robust_local_success": None, "robust_grasp": None, "robust_candidates": []}
    assert BestKnownPoint.from_dict(unmeasured).to_dict() == unmeasured   # R* asked for, but no rim grasp


@pytest.mark.parametrize(("field", "damaged", "expected"), [
    ("objective", "3.5", "expected a number"),
    ("iteration", True, "expected an integer"),
    ("iteration", 2.5, "expected an integer"),
    ("rim_local", 1, "expected true or false"),
    ("status", 7, "expected text"),
    ("quaternion", "0.5 0.5 0.5 0.5", "expected a list"),
    ("quaternion", [1.0, "0", 0.0, 0.0], "expected a number"),
    ("finger_joints", [0.1, 0.2], "expected a mapping"),
])
def test_a_damaged_field_is_an_input_error_naming_it_not_a_coercion(field, damaged, expected):
    """A log whose field holds the wrong JSON type (edited by hand, written by another tool) fails with the
    field's name instead of being read as something else: bool("false") would be True, int(2.5) 2."""
    data = evaluation().to_dict()
    assert EvaluationRecord.from_dict(data) == evaluation()
    with pytest.raises(InputError, match=f"field '{field}': {expected}"):
        EvaluationRecord.from_dict({**data, field: damaged})
