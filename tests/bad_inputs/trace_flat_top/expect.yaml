about: a balance over its range (readings stuck at the top)
fails_at: data
failing:
- tr
fragments:
- run_1.csv
- stays at 45 g
- over its range
- balance of larger range
