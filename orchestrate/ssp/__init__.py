"""SSP 1.0 systems of several FMUs: run by the project's master (``wmr-cosim run LOOP.ssp``; docs/ssp.md),
and the scenario's closed loop written as one (``export``: ``wmr-cosim export-ssp``; docs/engines.md).
"""
