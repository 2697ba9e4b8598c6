about: NaN in a trace's mass and an empty angle
fails_at: data
failing:
- tr
fragments:
- run_1.csv
- "column 'mass_g'"
- "the first is 'nan'"
- "column 'angle_deg'"
- the first is empty
- line 9
