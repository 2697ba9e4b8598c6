# Workstation profile: `snakemake --profile profiles/default`.
cores: 2
show-failed-logs: true
printshellcmds: false
keep-going: false
rerun-incomplete: true
latency-wait: 5
