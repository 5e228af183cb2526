"""Results container: shapes, power/energy against hand values, file round trips, atomic writes."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from hexapod_pin.errors import ParameterError
from hexapod_pin.results import Results


def _results(n: int = 11, seed: int = 0) -> Results:
    rng = np.random.default_rng(seed)
    legs = tuple(f"leg{i}" for i in range(1, 7))
    joints = tuple(f"leg{i}_{j}" for i in range(1, 7) for j in ("coxa", "femur", "tibia"))
    return Results(
        time=np.linspace(0.0, 1.0, n),
        support=rng.random((n, 6)) > 0.5,
        in_impact=np.zeros((n, 6), dtype=bool),
        foot_force_in_world=rng.normal(size=(n, 6, 3)),
        impact_force_in_world=np.zeros((n, 6, 3)),
        foot_moment_in_world=rng.normal(size=(n, 6, 3)),
        joint_torque=rng.normal(size=(n, 18)),
        joint_velocity=rng.normal(size=(n, 18)),
        qp_status=np.zeros(n, dtype=int),
        qp_iterations=np.ones(n, dtype=int),
        qp_solve_time=np.full(n, 1e-5),
        qp_slack=np.zeros(n),
        leg_names=legs,
        joint_names=joints,
        weight=65.727,
        metadata={"scenario": "name = 'x'\n"},
    )


def test_power_and_energy_by_hand() -> None:
    res = _results()
    res.joint_torque[:] = 2.0
    res.joint_velocity[:] = -3.0
    np.testing.assert_allclose(res.joint_power, -6.0)
    # |P| = 6 W for 1 s on each of 18 joints
    np.testing.assert_allclose(res.energy_per_joint, 6.0)
    assert res.total_energy == pytest.approx(108.0)


def test_round_trip(tmp_path: Path) -> None:
    res = _results()
    paths = res.save(tmp_path)
    back = Results.load(paths["npz"])
    np.testing.assert_array_equal(back.foot_force_in_world, res.foot_force_in_world)
    np.testing.assert_array_equal(back.support, res.support)
    assert back.leg_names == res.leg_names and back.weight == res.weight
    assert back.metadata["scenario"] == res.metadata["scenario"]
    frame = pd.read_csv(paths["csv"])
    assert len(frame) == res.n_steps
    np.testing.assert_allclose(frame["leg3_Fz"], res.foot_force_in_world[:, 2, 2], rtol=1e-9)
    np.testing.assert_allclose(frame["leg2_femur_power"], res.joint_power[:, 4], rtol=1e-9, atol=1e-12)
    assert not list(tmp_path.glob(".*part*"))


def test_bad_shapes_and_nan_are_rejected() -> None:
    res = _results()
    with pytest.raises(ParameterError, match="results.joint_torque"):
        Results(**{**res.__dict__, "joint_torque": np.zeros((3, 18))})
    bad = res.foot_force_in_world.copy()
    bad[2, 1, 0] = np.nan
    with pytest.raises(ParameterError, match="non-finite"):
        Results(**{**res.__dict__, "foot_force_in_world": bad})


def test_failed_write_leaves_nothing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    res = _results()

    def boom(*args: object, **kwargs: object) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(np.lib.format, "write_array", boom)
    with pytest.raises(OSError):
        res.save(tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_signal_during_the_npz_write_is_the_error_raised(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A SIGINT arriving while zipfile opens a member (numpy's own writer then replaces it with a
    ValueError from its cleanup) is raised as Terminated, and nothing is left behind."""
    import os
    import signal
    import zipfile

    from hexapod_pin.lifecycle import Terminated, terminating_signals_raise

    real = zipfile._get_compressor
    calls = []

    def signal_then_compressor(*args: object) -> object:
        calls.append(1)
        if len(calls) == 2:
            os.kill(os.getpid(), signal.SIGINT)  # lands while member 2 is being opened
        return real(*args)

    monkeypatch.setattr(zipfile, "_get_compressor", signal_then_compressor)
    with terminating_signals_raise(), pytest.raises(Terminated) as caught:
        _results().save(tmp_path)
    assert caught.value.signum == signal.SIGINT and len(calls) == 2
    assert list(tmp_path.iterdir()) == []


def test_error_inside_an_npz_member_is_the_error_raised(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A full disk while member 2 is being written: that OSError is raised (not zipfile's "Can't close
    the ZIP file while there is an open writing handle", which an archive closed with a member still
    open gives), nothing is left for ``ZipFile.__del__`` to report at exit and no file is left behind."""
    import gc
    import sys

    real = np.lib.format.write_array
    calls = []

    def write_then_fail(fp: object, array: np.ndarray, **kwargs: object) -> None:
        calls.append(1)
        if len(calls) == 2:
            fp.write(b"partial")  # type: ignore[attr-defined]
            raise OSError(28, "No space left on device")
        real(fp, array, **kwargs)

    unraisable: list[object] = []
    monkeypatch.setattr(np.lib.format, "write_array", write_then_fail)
    monkeypatch.setattr(sys, "unraisablehook", unraisable.append)
    with pytest.raises(OSError, match="No space left on device"):
        _results().save(tmp_path)
    gc.collect()
    assert len(calls) == 2 and unraisable == []
    assert list(tmp_path.iterdir()) == []


def test_signal_delivered_to_another_thread_is_held_back_too(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A SIGINT the kernel hands to another thread (a library's worker thread) runs its Python handler
    in the main thread at once, whatever the main thread's signal mask: it is held back as well and
    raised between members."""
    import signal
    import threading
    import time
    import zipfile

    from hexapod_pin.lifecycle import Terminated, terminating_signals_raise

    stop = threading.Event()
    other = threading.Thread(target=stop.wait, daemon=True)
    other.start()
    real = zipfile._get_compressor
    calls = []

    def signal_other_thread_then_compressor(*args: object) -> object:
        calls.append(1)
        if len(calls) == 2:
            assert other.ident is not None
            signal.pthread_kill(other.ident, signal.SIGINT)  # lands in the other thread
            time.sleep(0.05)  # its C handler has run: the main thread's Python handler is due
        return real(*args)

    monkeypatch.setattr(zipfile, "_get_compressor", signal_other_thread_then_compressor)
    try:
        with terminating_signals_raise(), pytest.raises(Terminated) as caught:
            _results().save(tmp_path)
    finally:
        stop.set()
    assert caught.value.signum == signal.SIGINT and len(calls) == 2
    assert list(tmp_path.iterdir()) == []


def test_unwritable_output_folder(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(ParameterError, match="out"):
        _results().save(blocker / "sub")


def _with_optional(n: int = 11) -> Results:
    res = _results(n)
    util = np.where(res.support, np.linspace(0.0, 0.9, n)[:, None] * np.linspace(0.5, 1.0, 6), np.nan)
    margin = np.linspace(3.0, -1.0, n)
    margin[0] = np.nan
    return Results(**{**res.__dict__, "friction_utilisation": util, "balance_margin": margin,
                      "metadata": {**res.metadata, "balance_margin_unit": "N"}})


def test_optional_fields_round_trip_csv_and_units(tmp_path: Path) -> None:
    res = _with_optional()
    paths = res.save(tmp_path)
    back = Results.load(tmp_path)
    np.testing.assert_array_equal(back.friction_utilisation, res.friction_utilisation)  # NaN in place
    np.testing.assert_array_equal(back.balance_margin, res.balance_margin)
    frame = pd.read_csv(paths["csv"])
    np.testing.assert_allclose(frame["leg4_friction_utilisation"], res.friction_utilisation[:, 3], rtol=1e-9)
    assert frame["leg4_friction_utilisation"].isna().sum() == (~res.support[:, 3]).sum()
    np.testing.assert_allclose(frame["balance_margin"][1:], res.balance_margin[1:], rtol=1e-9)
    units = pd.read_csv(paths["units"]).set_index("column")
    assert list(units.index) == list(frame.columns), "one unit row per results.csv column, same order"
    expected = {"time": "s", "leg3_Fz": "N", "leg3_Tx": "N m", "leg1_Fimpactz": "N", "leg2_femur_torque": "N m",
                "leg2_femur_velocity": "rad/s", "leg2_femur_power": "W", "leg5_support": "-",
                "leg4_friction_utilisation": "-", "balance_margin": "N", "qp_solve_time": "s"}
    for column, unit in expected.items():
        assert units.loc[column, "unit"] == unit, column
    assert "0 solved, 1 relaxed" in units.loc["qp_status", "description"]


def test_optional_fields_absent_by_default(tmp_path: Path) -> None:
    res = _results()
    assert res.friction_utilisation is None and res.balance_margin is None
    res.save(tmp_path)
    back = Results.load(tmp_path)
    assert back.friction_utilisation is None and back.balance_margin is None
    frame = pd.read_csv(tmp_path / "results.csv")
    assert not any("friction" in c or "margin" in c for c in frame.columns)


def test_optional_fields_bad_values_rejected() -> None:
    res = _results()
    base = res.__dict__
    with pytest.raises(ParameterError, match="results.friction_utilisation"):
        Results(**{**base, "friction_utilisation": np.zeros((res.n_steps, 5))})
    with pytest.raises(ParameterError, match="results.friction_utilisation"):
        Results(**{**base, "friction_utilisation": np.full((res.n_steps, 6), -0.1)})
    with pytest.raises(ParameterError, match="results.balance_margin"):
        Results(**{**base, "balance_margin": np.full(res.n_steps, np.inf)})
    with pytest.raises(ParameterError, match="results.balance_margin"):
        Results(**{**base, "balance_margin": np.zeros(res.n_steps + 1)})


def test_summary_reports_max_utilisation_and_min_margin() -> None:
    from hexapod_pin.summary import format_text, summarize

    res = _with_optional()
    util = res.friction_utilisation
    util[:, 2] = np.nan
    util[7, 2] = 0.97  # the largest, placed by hand
    res.balance_margin[4] = -2.5  # the smallest
    s = summarize(res)
    assert s["max_friction_utilisation"] == {"value": 0.97, "leg": "leg3", "time": pytest.approx(res.time[7])}
    assert s["min_balance_margin"] == {"value": -2.5, "time": pytest.approx(res.time[4]), "unit": "N"}
    text = format_text(s)
    assert "0.970 (leg3, t = 0.7000 s" in text and "-2.5 N (t = 0.4000 s)" in text
    plain = summarize(_results())
    assert plain["max_friction_utilisation"] is None and plain["min_balance_margin"] is None
    assert "friction utilisation" not in format_text(plain)


@pytest.mark.parametrize("damage", ["garbage", "truncated", "no_metadata", "bad_json", "pickled", "wrong_shape",
                                    "missing_array", "empty"])
def test_load_corrupt_file_names_the_file(tmp_path: Path, damage: str) -> None:
    res = _results()
    res.save(tmp_path)
    npz = tmp_path / "results.npz"
    good = np.load(npz, allow_pickle=False)
    arrays = {k: good[k] for k in good.files}
    good.close()
    if damage == "garbage":
        npz.write_bytes(b"\x00\xffnot a zip at all" * 10)
    elif damage == "truncated":
        npz.write_bytes(npz.read_bytes()[: npz.stat().st_size // 2])
    elif damage == "empty":
        npz.write_bytes(b"")
    else:
        if damage == "no_metadata":
            arrays.pop("metadata")
        elif damage == "bad_json":
            arrays["metadata"] = np.array("{not json")
        elif damage == "pickled":
            arrays["metadata"] = np.array([{"a": 1}], dtype=object)
        elif damage == "wrong_shape":
            arrays["joint_torque"] = arrays["joint_torque"][:, :3]
        elif damage == "missing_array":
            arrays.pop("qp_slack")
        np.savez(npz, **arrays)
    with pytest.raises(ParameterError) as info:
        Results.load(tmp_path)
    message = str(info.value)
    assert str(npz) in message and "\n" not in message
    assert "allow_pickle" not in message


def test_csv_values_are_each_value_formatted_with_10_significant_digits(tmp_path: Path) -> None:
    """results.csv (one %-format per row) holds, cell by cell, ``format(x, ".10g")`` of each column's
    value: the per-value formatting it replaced, over magnitudes 1e-300..1e300, -0.0 and integers."""
    res = _results(n=7, seed=3)
    scale = 10.0 ** np.arange(-300, 301, 100)[:, None]  # one magnitude per row
    res.foot_force_in_world[:] = res.foot_force_in_world * scale[:, :, None]
    res.joint_torque[0, :3] = [-0.0, 1.0 / 3.0, 2.0**60]
    res.save(tmp_path)
    header, *rows = (tmp_path / "results.csv").read_text().splitlines()
    cols = res.columns()
    assert header.split(",") == list(cols)
    expected = [",".join(format(float(c[k]), ".10g") for c in cols.values()) for k in range(res.n_steps)]
    assert rows == expected
    assert rows[0].split(",")[list(cols).index("leg1_coxa_torque")] == "-0"
