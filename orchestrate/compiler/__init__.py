"""Modelica -> explicit ODE -> FMU build (FMI 3.0 ME, FMI 2.0 ME, FMI 3.0 CS, FMI 2.0 CS).

Knows nothing of control.
"""
