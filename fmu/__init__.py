"""The HHA plant as an FMI 2.0 Co-Simulation FMU built with pythonfmu."""
