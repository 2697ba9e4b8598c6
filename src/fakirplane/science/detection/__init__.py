"""The avalanches of a balance trace, found by the detector. Entry points:

- ``choice.detection_of``: the method, the flagged-event policy and the settings of a config;
- ``episodes.detect_run_episodes``, ``episodes.EpisodeSettings``: the episode detector (default);
- ``detector.detect_dataset``, ``detector.DetectorSettings``: one dataset's avalanches, and the
  rates detector's settings with their defaults;
- ``qc``: each traces dataset's detection QC.
"""
