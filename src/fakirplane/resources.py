"""The package's own data files (schemas, templates), found wherever the package is installed."""

from __future__ import annotations

import functools
from importlib import resources
from pathlib import Path

import yaml

# libyaml where PyYAML was built with it: the same events and nodes as the pure-Python loader,
# about ten times faster. Every Snakemake run reads the config schema, the dataset schema and
# the study's settings with it before the first job (and the study thousands of dataset.yaml
# texts).
SAFE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def safe_load(text: str):
    """yaml.safe_load's result, read with SAFE_LOADER. libyaml's parser takes only an exact str
    (or bytes, or a stream), not a subclass of str such as Snakemake's AnnotatedString, which
    the study's settings hold in a project importing the workflow as a module (the paths that
    workflow.source_path gives): such text is passed on as a plain str."""
    return yaml.load(str(text), Loader=SAFE_LOADER)  # noqa: S506 - a safe loader


def data_file(*parts: str):
    """A file shipped inside the package (an importlib.resources Traversable)."""
    node = resources.files("fakirplane") / "assets"
    for part in parts:
        node = node / part
    return node


def read_text(*parts: str) -> str:
    return data_file(*parts).read_text(encoding="utf-8")


@functools.cache
def dataset_schema() -> dict:
    """The JSON schema of dataset.yaml (src/fakirplane/assets/dataset.schema.yaml)."""
    return safe_load(read_text("dataset.schema.yaml"))


def template_dir() -> Path:
    """The folder of the jinja2 templates of the LaTeX tables."""
    folder = data_file("templates")
    with resources.as_file(folder) as path:
        return Path(path)
