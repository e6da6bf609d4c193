"""The closed loop as an SSP (System Structure and Parameterization 1.0) archive.

``export`` writes one (``wmr-cosim export-ssp``): the plant FMU, the controller FMU, their connections
with units, the scenario's parameter values (``.ssv``) and its default experiment.
"""
