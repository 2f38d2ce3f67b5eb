"""The plant, controller and demo-plant FMUs (FMI 2.0 Co-Simulation), their builds, and the
one place that picks the plant FMU a command uses (``fmu.select``)."""

#: The --fmu help text of every command that runs the plant (standard library only, so
#: the command modules can use it at import time).
FMU_HELP = (
    "'native' (build/HHA_native.fmu, the plant in C), 'python' (build/HHA.fmu, pythonfmu) "
    "or an FMU file with the plant's interface (default: the fastest available: native "
    "when it is built or a C compiler is found, else python)"
)
