"""The plant, controller and demo-plant FMUs (FMI 2.0 Co-Simulation), their builds, and the
one place that picks the plant FMU a command uses (``fmu.select``)."""
