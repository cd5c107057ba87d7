"""Jacobi's own step plan walked in Python on another master's communication points (libcosim's, OMSimulator's)."""
from cosim.algorithm import Action, Jacobi

__all__ = ["jacobi_on_clock"]


def jacobi_on_clock(time_of):
    """A Jacobi class with no plan (so no C loop) whose step from tick n to n + ratio goes from time_of(n) to time_of(n + ratio)."""

    class JacobiOnAnotherClock(Jacobi):
        def __init__(self, system, base_step, ratios):
            super().__init__(system, base_step, ratios)
            self.system, self.jacobi, self.plan = system, self.plan, None

        def step(self, tick):
            ratios = dict(self.jacobi.ratios)
            for action, name in self.jacobi.operations:
                ratio, slave = ratios[name], self.system.slaves[name]
                if tick % ratio:
                    continue
                if action == Action.SET_INPUTS:
                    slave.set_inputs()
                elif action == Action.DO_STEP:
                    slave.do_step(time_of(tick), time_of(tick + ratio) - time_of(tick))
                elif action == Action.GET_OUTPUTS:
                    slave.get_outputs()
                else:
                    for link in self.system.outgoing[name]:
                        link.transfer()

    return JacobiOnAnotherClock
