"""The workflow is lint clean: snakefmt, and snakemake --lint.

One lint is expected and accepted: "Specify a conda environment or container for each rule".
The software of every rule is pinned in requirements.txt and installed into one virtual
environment by pip (no conda, by design), so that lint cannot apply; any other lint fails.
"""

from __future__ import annotations

import re
import subprocess

from conftest import REPO, snakemake, snakemake_cmd

ACCEPTED = {"Specify a conda environment or container for each rule."}


def test_snakemake_lint_has_no_other_lints():
    proc = snakemake("--lint", "--cores", "1", cwd=REPO, timeout=300)
    text = proc.stdout + proc.stderr
    lints = re.findall(r"^\s*\* (.+?):\s*$", text, flags=re.MULTILINE)
    assert lints, "snakemake --lint printed no lint at all; the parser may be stale:\n" + text
    unexpected = sorted(set(lints) - ACCEPTED)
    assert not unexpected, text


def test_snakefmt_clean():
    proc = subprocess.run(
        [
            str(snakemake_cmd()[0]).replace("snakemake", "snakefmt"),
            "--check",
            "Snakefile",
            "workflow/",
        ],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
