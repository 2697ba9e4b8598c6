about: the tilt angle going back by 3 deg
fails_at: data
failing:
- tr
fragments:
- run_1.csv
- the angle decreases, by up to 2.5 deg
- lines 42, 43
- inclinometer
