"""Provenance: which raw files (by SHA-256), config values and code made each result."""

from __future__ import annotations

import hashlib
from collections.abc import Iterable
from pathlib import Path

from . import __version__


def sha256_file(path: str | Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def code_digest(roots: Iterable[str | Path]) -> str:
    """One SHA-256 over every source file under the given folders (names and contents).

    Content-based rather than a commit id, so two builds of the same code agree byte for byte
    whether or not the tree is a git checkout.
    """
    digest = hashlib.sha256()
    for root in map(Path, roots):
        files = [root] if root.is_file() else sorted(root.rglob("*"))
        for path in files:
            if not path.is_file() or "__pycache__" in path.parts:
                continue
            # Names relative to the root, so the digest does not depend on where the code lives.
            name = path.name if path == root else path.relative_to(root).as_posix()
            digest.update(f"{root.name}/{name}".encode())
            digest.update(b"\0")
            digest.update(path.read_bytes())
    return digest.hexdigest()


def provenance_record(
    depends: dict[str, list[str]],
    config_used: dict,
    code_roots: Iterable[str | Path],
) -> dict:
    """{output: {inputs: {path: sha256}, sha256: own hash}} plus the config and code version."""
    hashes: dict[str, str] = {}

    def cached(path: str) -> str:
        if path not in hashes:
            hashes[path] = sha256_file(path)
        return hashes[path]

    outputs = {}
    for output, inputs in sorted(depends.items()):
        outputs[output] = {
            "sha256": cached(output) if Path(output).is_file() else None,
            "inputs": {p: cached(p) for p in sorted(set(map(str, inputs)))},
        }
    return {
        "code": {"package_version": __version__, "source_sha256": code_digest(code_roots)},
        "config": config_used,
        "outputs": outputs,
    }
