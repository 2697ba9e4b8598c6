"""The forest calculator: how much a forest of trunks or piles stabilises a layer. Entry points:

- ``calculator.scenario_result``, ``calculator.bottom_from_fits``: one scenario's result;
- ``inputs.check_inputs``, ``inputs.GRAIN_MM_BOUNDS``: every problem of a scenario at once, and
  the grain sizes it accepts.
"""
