about: a tilt log that starts after the balance log
fails_at: data
failing:
- tr
fragments:
- run_1_balance.csv
- 10 weighings outside the span of the tilt log run_1_tilt.csv (5-30 s)
- lines 2, 3, 4, 5, 6 and 5 more
- on the same clock as the balance
