"""The worker jobs of the incident wave: taken at their sample, failures reported."""

import pytest

from cylinder_hydro.incident_wave import DelayedJob


def _fails(message):
    raise ValueError(message)


def test_a_job_is_taken_at_its_sample_and_not_before():
    job = DelayedJob("test-job", delay_steps=3)
    try:
        assert not job.running
        job.submit(10, pow, 2, 5)
        assert job.running
        warnings = []
        assert job.due(12) is None and job.take(12, "power", warnings) is None
        assert job.running  # not due yet: still held
        assert job.take(13, "power", warnings) == 32  # waited for at its sample
        assert not job.running and job.due(14) is None
        assert warnings == []
    finally:
        job.close()


def test_a_failed_job_gives_none_and_a_warning():
    job = DelayedJob("test-job", delay_steps=0)
    try:
        job.submit(0, _fails, "singular window")
        warnings = []
        assert job.take(0, "spectral decomposition", warnings) is None
        assert warnings == ["spectral decomposition failed: singular window"]
        assert not job.running
    finally:
        job.close()


def test_other_errors_are_not_swallowed():
    job = DelayedJob("test-job", delay_steps=0)
    try:
        job.submit(0, divmod, 1, 0)
        with pytest.raises(ZeroDivisionError):
            job.take(0, "division", [])
    finally:
        job.close()


def test_a_failed_decomposition_leaves_the_last_tones_in_use(monkeypatch):
    import math

    from cylinder_hydro import incident_wave
    from cylinder_hydro.loads import EstimatorConfig

    config = EstimatorConfig(max_components=4, identification_window=4.0, time_step=0.05)
    wave = incident_wave.WaveIdentifier(config, delay_steps=0)
    try:
        warnings, tones = [], ()
        n = 0
        for n in range(80):  # the window full: one decomposition, taken at once
            tones = wave.identify(0.1 * math.cos(3.0 * n * 0.05), n, warnings)
        assert tones and warnings == []
        monkeypatch.setattr(incident_wave, "decompose_window",
                            lambda *args: _fails("no tone"))
        for n in range(80, 100):  # the next decomposition is due at 99
            assert wave.identify(0.1 * math.cos(3.0 * n * 0.05), n, warnings) == tones
        assert warnings == ["spectral decomposition failed: no tone"]
    finally:
        wave.close()
