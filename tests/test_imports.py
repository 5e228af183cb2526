"""What the CLI imports: a run without plots or replay loads no plotting, SciPy, viewer, simulator or
study stack (issue 17: their imports were ~0.8 s of a 1.6 s command), and the light replacements of
what it no longer imports give what they replace."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import tomllib

ROOT = Path(__file__).resolve().parents[1]

#: Top-level packages (and stdlib modules) a no-plot CLI run must not import, with what pulls them in.
HEAVY = {
    "matplotlib": "plots (only --plot-only or a run with plots)",
    # numba (the compiled kernels) imports scipy, scipy.linalg (its BLAS check) and importlib.metadata itself
    "scipy.integrate": "the reference integrators", "scipy.optimize": "polish's fallback, the phase-1 LP",
    "scipy.interpolate": "terrain height maps",
    "meshcat": "the replay (viz)",
    "mujoco": "the MuJoCo validation",
    "dask": "the sweeps",
    "distributed": "the sweeps",
    "pandas": "Results.to_dataframe",
    "pyarrow": "the sweeps' Parquet",
    "xml.sax": "model.urdf's quoteattr (local now)",
}

_PROBE = """
import json, sys
sys.path.insert(0, {root!r})
{body}
heavy = {heavy!r}
print(json.dumps(sorted(h for h in heavy if h in sys.modules or any(m.startswith(h + ".") for m in sys.modules))))
"""


def _heavy_imported(body: str, cwd: Path) -> list[str]:
    """The :data:`HEAVY` modules in ``sys.modules`` after ``body`` runs in a fresh interpreter."""
    code = _PROBE.format(root=str(ROOT), body=body, heavy=list(HEAVY))
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=cwd, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return list(json.loads(proc.stdout.strip().splitlines()[-1]))


def test_importing_the_cli_loads_none_of_the_heavy_stacks(tmp_path: Path) -> None:
    assert _heavy_imported("import hexapod_pin.cli", tmp_path) == []


def test_a_run_without_plots_or_replay_loads_none_of_them(tmp_path: Path) -> None:
    body = (
        "from hexapod_pin.cli import main\n"
        f"assert main(['--scenario', 'staircase', '--out', {str(tmp_path / 'out')!r}, '--no-plots', '--no-html', "
        "'--quiet']) == 0"
    )
    assert _heavy_imported(body, tmp_path) == []
    assert (tmp_path / "out" / "results.npz").is_file()


def test_the_probe_sees_a_heavy_import(tmp_path: Path) -> None:
    """Negative control: drawing one figure imports matplotlib, the SciPy reference integrator SciPy."""
    body = (
        "import numpy as np\n"
        "from hexapod_pin import plots\n"
        "plots._figure((2.0, 2.0))\n"
        "import hexapod_pin.reference.landing_ivp\n"
    )
    assert {"matplotlib", "scipy.integrate"} <= set(_heavy_imported(body, tmp_path))


def test_versions_in_the_metadata_are_the_installed_distributions() -> None:
    """The results' versions (module ``__version__``) equal importlib.metadata's, hexapod_pin's pyproject's."""
    import importlib.metadata

    from hexapod_pin.pipeline import _installed_versions

    versions = dict(_installed_versions())
    assert list(versions) == ["hexapod_pin", "pin", "proxsuite", "numpy"]
    for dist in ("pin", "proxsuite", "numpy"):
        assert versions[dist] == importlib.metadata.version(dist), dist
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert versions["hexapod_pin"] == project["version"]


@pytest.mark.parametrize("value", ["hexapod", 'say "hi"', "it's", "both ' and \"", "<a&b>\n\r\t", ""])
def test_urdf_quoteattr_is_the_standard_librarys(value: str) -> None:
    from xml.sax.saxutils import quoteattr as reference

    from hexapod_pin.model.urdf import quoteattr

    assert quoteattr(value) == reference(value)


def test_polish_kkt_solve_matches_scipys_lapack_dgesv() -> None:
    """``polish._dgesv`` (numpy) against SciPy's LAPACK dgesv: same x on regular systems (to the
    conditioning's rounding), a failure flag where an LU pivot is exactly zero."""
    from scipy.linalg.lapack import dgesv

    from hexapod_pin.qp.polish import _dgesv

    rng = np.random.default_rng(7)
    for n in (1, 5, 30):
        a = rng.normal(size=(n, n)) + n * np.eye(n)
        b = rng.normal(size=n)
        x, info = _dgesv(a, b)
        _, _, x_ref, info_ref = dgesv(a, b)
        assert info == 0 and info_ref == 0
        cond = np.linalg.cond(a)
        np.testing.assert_allclose(x, x_ref, rtol=0, atol=100 * cond * np.finfo(float).eps * np.abs(x_ref).max())
    singular = np.array([[1.0, 2.0], [2.0, 4.0]])
    _, info = _dgesv(singular, np.ones(2))
    assert dgesv(singular, np.ones(2))[3] > 0 and info != 0
