"""The avalanches of a balance trace, found by the detector. Entry points:

- ``detector.detect_dataset``, ``detector.DetectorSettings``: one dataset's avalanches, and the
  detector's settings with their defaults.
"""
