about: a trace named with a leading zero (run_01.csv for run 1)
fails_at: data
failing:
- tr
fragments:
- run_01.csv
- leading zero
- name it run_1.csv
