"""fakirplane: from raw avalanche mass logs to the stability of a layer on a fakir plane."""

__version__ = "0.1.0"
