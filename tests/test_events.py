"""Events: a slack tether, the sensor's range and the table's travel limit are reported and the run goes on."""
import numpy as np
import pytest

from cosim.simulation import simulate
from cosim_cli import main as cli


@pytest.mark.slow
def test_slack_tether_range_and_travel_limit_are_reported_as_events_and_the_run_goes_on(ssp_path, tmp_path,
                                                                                        capsys):
    assert cli.main(["run", str(ssp_path), "--stop-time", "30", "--set", "vehicle.initial_rate=0.05",
                     "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out
    result = simulate(ssp_path, stop_time=30, parameters={"vehicle.initial_rate": 0.05})
    events = {event.variable: event for event in result.events}
    assert set(events) == {"vehicle.slack", "sensor.in_range", "table.saturated"}
    assert events["sensor.in_range"].initial is True and events["vehicle.slack"].initial is False
    for event in events.values():
        first = np.flatnonzero(result.data[event.variable] != result.data[event.variable][0])[0]
        assert event.first_time == result.data["time"][first]
        assert f"[EVENT] {event.variable.split('.')[0]}: event: {event.variable} became" in printed
    assert result.data["time"][-1] == 30.0


def test_a_nominal_run_has_no_events(ssp_path):
    assert simulate(ssp_path, stop_time=20).events == []
