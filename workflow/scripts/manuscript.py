"""Compile the manuscript with latexmk (pdflatex, no shell escape, reproducible bytes)."""

from pathlib import Path

from fakirplane.errors import InputError, Problem
from fakirplane.io.script import run_script
from fakirplane.report.manuscript import TEX_FIX, LatexError, TexNotFound, build_pdf


def main(snakemake):
    inp = snakemake.input
    out_pdf = Path(snakemake.output[0])
    try:
        build_pdf(
            inp.tex,
            out_pdf,
            workdir=snakemake.params.workdir,
            # the folders of the generated tables and figures this run made
            inputs=sorted({str(Path(f).parent) for f in [*inp.tables, *inp.figures]}),
        )
    except TexNotFound as error:
        raise InputError(
            [Problem("the config (manuscript: true)", str(error), TEX_FIX)],
            title="no TeX to build the manuscript",
        ) from None
    except LatexError as error:
        raise InputError(
            [Problem(snakemake.input.tex, str(error), "see the TeX log quoted above")],
            title="the manuscript does not compile",
        ) from None


run_script(snakemake, main)  # noqa: F821 - injected by Snakemake
