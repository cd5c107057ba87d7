"""The soak: a long run keeps its memory, time and attitude in bounds (shortened here)."""
import math

from cosim_tools.soak import soak


def test_a_shortened_soak_keeps_memory_time_and_attitude_in_bounds(ssp_path):
    report = soak(ssp_path, hours=0.1, segments=6)
    assert report.final_time == 360.0
    assert report.samples_missed == 0
    assert [s.controller_samples for s in report.segments] == [120] * 6
    assert report.rss_growth_bytes < 2 * 1024 * 1024
    assert all(s.log_records == 0 for s in report.segments)
    arcsec = math.pi / 648000.0
    assert all(s.attitude_max < 5 * arcsec and 0 < s.attitude_rms < 2 * arcsec for s in report.segments)
