# Workstation profile: `snakemake --profile profiles/default`.
cores: 2
# Job messages reach the terminal through stderr; showing the log again would print them twice.
show-failed-logs: false
printshellcmds: false
keep-going: false
rerun-incomplete: true
latency-wait: 5
