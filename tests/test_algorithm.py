"""The master's algorithms and stepping loop against fake slaves: no FMU, no gcc, milliseconds."""
from types import SimpleNamespace

import pytest

from cosim.algorithm import Action, GaussSeidel, Jacobi, Operation, StepPlan, step_ratios
from cosim.errors import CosimError
from cosim.execution import Execution
from cosim.observers import Observer


class FakeSlave:
    """x(t + h) = x(t) + h * u: an integrator whose input buffer is copied in by ``set_inputs``."""

    def __init__(self, name, calls, source=None):
        self.name, self.calls = name, calls
        self.state = 1.0 if source is not None else 0.0
        self.input_buffer = self.input = self.output = 0.0
        self.source = source  # the constant slope of a slave with no input

    def set_inputs(self):
        self.calls.append(("set", self.name))
        self.input = self.input_buffer

    def do_step(self, time, h):
        self.calls.append(("step", self.name, time, h))
        self.state += h * (self.source if self.source is not None else self.input)

    def get_outputs(self):
        self.calls.append(("get", self.name))
        self.output = self.state


class FakeLink:
    def __init__(self, source, target, calls):
        self.source, self.target, self.calls = source, target, calls

    def transfer(self):
        self.calls.append(("transfer", self.source.name, self.target.name))
        self.target.input_buffer = self.source.output


def chain(calls):
    """``a`` ramps at slope 1; ``b`` integrates ``a``: b(t) = t^2 / 2 in continuous time."""
    a = FakeSlave("a", calls, source=1.0)
    b = FakeSlave("b", calls)
    link = FakeLink(a, b, calls)
    return SimpleNamespace(slaves={"a": a, "b": b}, outgoing={"a": [link], "b": []}), a, b


def run(algorithm_class, ticks, h=0.5, ratios=None):
    calls = []
    system, a, b = chain(calls)
    a.get_outputs(), b.get_outputs()  # the initial outputs and exchange, as after initialization
    system.outgoing["a"][0].transfer()
    calls.clear()
    algorithm = algorithm_class(system, h, ratios or {"a": 1, "b": 1})
    Execution(system, algorithm).run(0, ticks)
    return calls, a, b


def test_gauss_seidel_calls_each_slave_in_order_and_passes_the_new_output_on_in_the_same_step():
    calls, a, b = run(GaussSeidel, 1)
    assert calls == [("set", "a"), ("step", "a", 0.0, 0.5), ("get", "a"), ("transfer", "a", "b"),
                     ("set", "b"), ("step", "b", 0.0, 0.5), ("get", "b")]


def test_jacobi_steps_every_slave_from_the_old_outputs_then_exchanges():
    calls, a, b = run(Jacobi, 1)
    assert calls == [("set", "a"), ("step", "a", 0.0, 0.5), ("get", "a"), ("set", "b"), ("step", "b", 0.0, 0.5),
                     ("get", "b"), ("transfer", "a", "b")]


@pytest.mark.parametrize("algorithm_class, delay", [(GaussSeidel, 0), (Jacobi, 1)])
def test_the_known_answer_of_each_algorithm_on_the_integrator_chain(algorithm_class, delay):
    """a(n) = 1 + n h exactly; b integrates by forward Euler the a it sees at step n: a(n + 1) under
    Gauss-Seidel (a has stepped already), a(n) under Jacobi (one step of delay).  So b(N) = h N + h^2 N (N + 1) / 2
    and h N + h^2 N (N - 1) / 2."""
    h, ticks = 0.5, 8
    _, a, b = run(algorithm_class, ticks, h)
    assert a.state == 1.0 + ticks * h
    assert b.state == h * ticks + h * h * ticks * (ticks + 1 - 2 * delay) / 2


def test_a_slower_component_steps_only_on_its_ticks_with_its_own_step():
    calls, _, _ = run(GaussSeidel, 4, h=0.25, ratios={"a": 1, "b": 2})
    steps = [call for call in calls if call[0] == "step" and call[1] == "b"]
    assert steps == [("step", "b", 0.0, 0.5), ("step", "b", 0.5, 0.5)]


SET, STEP, GET, TRANSFER = Action.SET_INPUTS, Action.DO_STEP, Action.GET_OUTPUTS, Action.TRANSFER


def test_each_algorithm_is_its_plan_of_one_tick_as_data():
    system, _, _ = chain([])
    gauss_seidel = GaussSeidel(system, 0.25, {"a": 1, "b": 2}).plan
    assert gauss_seidel == StepPlan(0.25, (("a", 1), ("b", 2)), (
        (SET, "a"), (STEP, "a"), (GET, "a"), (TRANSFER, "a"), (SET, "b"), (STEP, "b"), (GET, "b"), (TRANSFER, "b")))
    jacobi = Jacobi(system, 0.25, {"a": 1, "b": 2}).plan
    assert jacobi.operations == ((SET, "a"), (STEP, "a"), (GET, "a"), (SET, "b"), (STEP, "b"), (GET, "b"),
                                 (TRANSFER, "a"), (TRANSFER, "b"))
    assert jacobi.ratios == gauss_seidel.ratios and jacobi.base_step == 0.25


def test_the_python_loop_executes_the_plan_it_is_given_whatever_its_order():
    """A plan no algorithm makes (b first, a only read): the calls are its operations, on the ticks each is due."""
    calls = []
    system, _, _ = chain(calls)
    plan = StepPlan.of(0.5, {"a": 2, "b": 1}, [(STEP, "b"), (GET, "a"), (TRANSFER, "a"), (SET, "b")])
    plan.bind(system)(0, 3)
    assert calls == [("step", "b", 0.0, 0.5), ("get", "a"), ("transfer", "a", "b"), ("set", "b"),
                     ("step", "b", 0.5, 0.5), ("set", "b"),
                     ("step", "b", 1.0, 0.5), ("get", "a"), ("transfer", "a", "b"), ("set", "b")]


@pytest.mark.parametrize("ratios, operations, message", [
    ({"a": 1}, [(STEP, "c")], "DO_STEP names 'c', which has no step ratio"),
    ({"a": 0}, [], "the step ratio of a is 0, not a whole number >= 1"),
    ({"a": 1.0}, [], "the step ratio of a is 1.0, not a whole number >= 1"),
    ({"a": True}, [], "the step ratio of a is True, not a whole number >= 1"),
    ({"a": 1}, [(STEP, "a"), (7, "a")], "operation 1 on 'a' has action 7, not one of SET_INPUTS, DO_STEP, "),
], ids=["unknown component", "zero", "float", "bool", "unknown action"])
def test_a_plan_with_an_unknown_component_or_a_ratio_that_is_no_whole_number_is_refused(ratios, operations, message):
    with pytest.raises(CosimError, match=f"^step plan: {message}"):
        StepPlan.of(0.5, ratios, operations)


def test_step_ratios_refuse_a_step_that_is_no_whole_multiple_and_unknown_components():
    system, _, _ = chain([])
    assert step_ratios(system, 0.05, {"b": 0.5}) == {"a": 1, "b": 10}
    with pytest.raises(CosimError, match="not a whole multiple"):
        step_ratios(system, 0.05, {"b": 0.12})
    with pytest.raises(CosimError, match="unknown component 'c'"):
        step_ratios(system, 0.05, {"c": 0.1})


class Tracing(Observer):
    def __init__(self, calls, fail_at=None):
        self.calls, self.fail_at = calls, fail_at

    def initialized(self, system, tick):
        self.calls.append(("initialized", tick))

    def step_complete(self, system, tick):
        self.calls.append(("complete", tick, system.slaves["b"].state))
        if tick == self.fail_at:
            raise KeyboardInterrupt

    def finished(self, system, tick):
        self.calls.append(("finished", tick))

    def abandoned(self, system):
        self.calls.append(("abandoned",))


def test_observers_are_called_in_the_documented_order_and_see_the_stepped_system():
    calls = []
    system, _, _ = chain([])
    Execution(system, GaussSeidel(system, 0.5, {"a": 1, "b": 1}), [Tracing(calls)]).run(3, 5)
    assert calls == [("initialized", 3), ("complete", 4, 0.75), ("complete", 5, 1.75), ("finished", 5)]


class EveryThird(Observer):
    def __init__(self, calls):
        self.calls = calls

    def step_complete(self, system, tick):
        self.calls.append(("third", tick, system.slaves["b"].state))

    def next_call(self, tick):
        return tick + 3 - tick % 3


class Never(Observer):
    def __init__(self, calls):
        self.calls = calls

    def step_complete(self, system, tick):
        self.calls.append(("never", tick))

    def next_call(self, tick):
        return None


def test_observers_are_called_only_at_the_ticks_they_name_and_never_when_they_say_none():
    """b(n) = h n + h^2 n (n + 1) / 2 under Gauss-Seidel (see above), at ticks 3 and 6 of 7 from tick 1."""
    calls = []
    system, _, _ = chain([])
    Execution(system, GaussSeidel(system, 0.5, {"a": 1, "b": 1}), [EveryThird(calls), Never(calls)]).run(1, 7)
    assert calls == [("third", 3, 0.5 * 2 + 0.25 * 2 * 3 / 2), ("third", 6, 0.5 * 5 + 0.25 * 5 * 6 / 2)]


def test_an_interrupted_loop_abandons_every_observer_and_the_interrupt_propagates():
    calls, other = [], []
    system, _, _ = chain([])
    execution = Execution(system, GaussSeidel(system, 0.5, {"a": 1, "b": 1}),
                          [Tracing(calls, fail_at=2), Tracing(other)])
    with pytest.raises(KeyboardInterrupt):
        execution.run(0, 10)
    assert calls[-1] == ("abandoned",) and other[-1] == ("abandoned",)
    assert ("finished", 10) not in calls and [c for c in other if c[0] == "complete"][-1][1] == 1
