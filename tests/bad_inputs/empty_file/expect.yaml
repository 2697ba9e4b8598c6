about: an empty avalanches.csv
fails_at: data
failing:
- empty
fragments:
- avalanches.csv, line 1
- file is empty
- run,event,angle_deg,mass_g
