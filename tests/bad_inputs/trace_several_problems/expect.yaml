about: one trace with three problems, all reported
fails_at: data
failing:
- tr
fragments:
- run_1.csv
- time does not increase
- the angle decreases
- "the first is 'abc'"
