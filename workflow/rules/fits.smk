# Stage "fits": one job per series (a grain size): the thickness and mass balance of its
# datasets, the likelihood of all its planes (theta1 per plane, theta2 and lambda shared: the
# reported fits), and beside it the paper's least-squares fits (the bottom fit with both laws
# compared, then the fakir fits with theta2 and lambda held at it).


rule fits:
    input:
        unpack(series_raw_inputs),
        code=code("fits"),
    output:
        points="results/series/{series}/points.csv",
        qc="results/series/{series}/qc.csv",
        fits="results/series/{series}/fits.json",
    log:
        "logs/series/{series}.log",
    benchmark:
        "logs/benchmarks/series/{series}.tsv"
    group:
        "series"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=30,
    params:
        series="{series}",
        groups=series_groups,
        law=config["law"],
        packing_sd=config["likelihood"]["packing_fraction_sd"],
        run_effects=config["likelihood"]["run_effects"],
        uncertainty=config["uncertainty"],
        warn_fraction=config["mass_balance"]["warn_fraction"],
        error_fraction=config["mass_balance"]["error_fraction"],
    script:
        "../scripts/fits.py"
