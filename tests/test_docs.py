"""The documents name files that exist: every repository path in backticks in the README, the
raw-data and config READMEs and docs/ (placeholders such as <dataset_id> or * aside)."""

from __future__ import annotations

import re

import pytest
from conftest import REPO

DOCUMENTS = ["README.md", "raw_data/README.md", "config/README.md"] + sorted(
    str(p.relative_to(REPO)) for p in (REPO / "docs").glob("*.md")
)
# Paths into the tracked tree (results/ and logs/ are what a build writes, not named here).
TRACKED = ("src/", "workflow/", "config/", "docs/", "tests/", "benchmarks/", "manuscript/",
           "profiles/", "raw_data/", ".ci/")  # fmt: skip


def named_paths(text: str) -> list[str]:
    paths = (m.group(1).rstrip(".,:;)") for m in re.finditer(r"`([^`\s]+)`", text))
    return [p for p in paths if p.startswith(TRACKED) and not re.search(r"[<>*{}$]", p)]


def test_paths_are_read_from_backticks_and_placeholders_are_left_out():
    text = "see `src/a.py`, `raw_data/<id>/` and `results/x.csv`; run `make paper`."
    assert named_paths(text) == ["src/a.py"]


def exists(path: str) -> bool:
    """A path exists; a test's node id (`tests/test_x.py::test_name`) where its file defines it."""
    file, _, test = path.partition("::")
    if not (REPO / file).is_file() if test else not (REPO / file).exists():
        return False
    return not test or bool(
        re.search(rf"^def {re.escape(test)}\(", (REPO / file).read_text(), re.M)
    )


def test_a_test_named_by_its_node_id_exists_where_its_file_defines_it():
    assert exists("tests/test_docs.py::test_every_path_a_document_names_exists")
    assert not exists("tests/test_docs.py::test_that_is_not_there")
    assert not exists("tests/no_such_file.py::test_every_path_a_document_names_exists")


@pytest.mark.parametrize("document", DOCUMENTS)
def test_every_path_a_document_names_exists(document):
    missing = [p for p in named_paths((REPO / document).read_text()) if not exists(p)]
    assert missing == [], f"{document} names paths that do not exist: {missing}"
