# Stage "detect": the avalanches of every dataset given as balance traces (runs.csv and
# traces/: one file, or a balance and a tilt log, per run), written as the event table the fits
# read, and a figure per dataset to check them by eye. A dataset given as avalanches.csv has no
# job here.


rule detect:
    input:
        unpack(trace_raw_inputs),
        code=code("detect"),
    output:
        events=detected_file("avalanches.csv"),
        detections=detected_file("detections.csv"),
        runs=detected_file("runs.csv"),
        qc=detected_file("detection_qc.json"),
    log:
        "logs/detect/{series}/{dataset}.log",
    benchmark:
        "logs/benchmarks/detect/{series}/{dataset}.tsv"
    group:
        "series"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    params:
        settings=config["detection"],
    script:
        "../scripts/detect.py"


rule detect_figure:
    input:
        unpack(trace_raw_inputs),
        detections=detected_file("detections.csv"),
        runs=detected_file("runs.csv"),
        qc=detected_file("detection_qc.json"),
        code=code("detect_figure"),
    output:
        png=report(
            "results/figures/traces/{series}/{dataset}.png",
            caption="../report/traces.rst",
            category="Traces",
            subcategory="{dataset}",
        ),
    log:
        "logs/detect_figure/{series}/{dataset}.log",
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    script:
        "../scripts/detect_figure.py"


# Every traces dataset's check figure (none when every dataset is an event table).
rule traces:
    input:
        TRACE_FIGURES,
