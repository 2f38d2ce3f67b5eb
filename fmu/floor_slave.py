"""A trivial pythonfmu slave (one input, one output, y = 2 u): the benchmark's floor.

What any pythonfmu FMU costs per fmpy step before its own work. Built by
``hha_ctrl.bench.build_floor_fmu``; not part of the HHA FMU.
"""

from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class Floor(Fmi2Slave):
    """y = 2 u."""

    author = "hha-cosim developers"
    description = "Trivial FMU: the cost of a pythonfmu co-simulation step"

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.u = 0.0
        self.y = 0.0
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output))

    def do_step(self, current_time: float, step_size: float) -> bool:
        self.y = 2.0 * self.u
        return True
