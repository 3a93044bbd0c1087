"""A battery of bad inputs, as a hostile new user would type them: each must end in a
clear one-line error that names the culprit, a non-zero exit, and no traceback; none
may be accepted and give wrong or mixed results.

Each case is ``(id, files, argv, pattern)``: ``files`` are written into a fresh
directory first (name -> text, or bytes), ``argv`` is the command line with ``{d}``
standing for that directory, ``pattern`` a regular expression the error message must
match. Every case runs in its own directory, in this process (``vfedema.cli.main``).
"""

import re

import numpy as np
import pytest

from vfedema.cli import main

PICKLED = None  # filled lazily: a .npy holding a pickled object array


def _npy(a) -> bytes:
    import io

    buf = io.BytesIO()
    np.save(buf, a, allow_pickle=True)
    return buf.getvalue()


def _pickled_npy() -> bytes:
    return _npy(np.array([{"mu": 1.0}], dtype=object))


GOOD = 'extends = "coarse"\n'
COARSE_CELLS = 2088

CASES = [
    # --- configuration sources
    (
        "unknown-preset",
        {},
        ["voicing", "nosuchpreset", "--out", "{d}/o"],
        r"nosuchpreset.*neither a \.toml file nor a preset",
    ),
    (
        "toml-syntax",
        {"c.toml": "[solid\nnu = 0.4\n"},
        ["voicing", "{d}/c.toml", "--out", "{d}/o"],
        r"c\.toml.*invalid TOML",
    ),
    (
        "toml-not-utf8",
        {"c.toml": b"[solid]\nnu = 0.4 # \xff\xfe\n"},
        ["voicing", "{d}/c.toml", "--out", "{d}/o"],
        r"c\.toml.*UTF-8",
    ),
    ("toml-is-dir", {"c.toml/x": ""}, ["voicing", "{d}/c.toml", "--out", "{d}/o"], r"c\.toml.*directory"),
    ("toml-missing", {}, ["voicing", "{d}/none.toml", "--out", "{d}/o"], r"none\.toml.*(does not exist|neither)"),
    ("unknown-section", {"c.toml": GOOD + "[sold]\nnu = 0.4\n"}, ["voicing", "{d}/c.toml", "--out", "{d}/o"], r"sold"),
    (
        "unknown-key",
        {"c.toml": GOOD + "[solid]\nnuu = 0.4\n"},
        ["voicing", "{d}/c.toml", "--out", "{d}/o"],
        r"solid\.nuu",
    ),
    ("section-not-table", {"c.toml": GOOD + "solid = 3\n"}, ["voicing", "{d}/c.toml", "--out", "{d}/o"], r"\[solid\]"),
    (
        "extends-not-string",
        {"c.toml": "extends = 3\n"},
        ["voicing", "{d}/c.toml", "--out", "{d}/o"],
        r"extends.*string",
    ),
    (
        "extends-itself",
        {"c.toml": 'extends = "c.toml"\n'},
        ["voicing", "{d}/c.toml", "--out", "{d}/o"],
        r"extends.*(itself|loop)",
    ),
    (
        "extends-loop",
        {"a.toml": 'extends = "b.toml"\n', "b.toml": 'extends = "a.toml"\n'},
        ["voicing", "{d}/a.toml", "--out", "{d}/o"],
        r"extends.*loop",
    ),
    (
        "extends-missing",
        {"c.toml": 'extends = "nope.toml"\n'},
        ["voicing", "{d}/c.toml", "--out", "{d}/o"],
        r"nope\.toml",
    ),
    # --- values
    (
        "nu-range",
        {},
        ["voicing", "coarse", "--out", "{d}/o", "--set", "solid.nu=0.7"],
        r"solid\.nu = 0\.7 is out of range",
    ),
    ("nu-type", {}, ["voicing", "coarse", "--out", "{d}/o", "--set", "solid.nu=abc"], r"solid\.nu.*number"),
    (
        "steps-float",
        {},
        ["voicing", "coarse", "--out", "{d}/o", "--set", "time.n_steps=1.5"],
        r"time\.n_steps.*integer",
    ),
    ("dt-zero", {}, ["voicing", "coarse", "--out", "{d}/o", "--set", "time.dt=0"], r"time\.dt = 0"),
    (
        "psub-inf",
        {},
        ["voicing", "coarse", "--out", "{d}/o", "--set", "voicing.psub_pa=inf"],
        r"voicing\.psub_pa.*finite",
    ),
    (
        "psub-nan",
        {},
        ["voicing", "coarse", "--out", "{d}/o", "--set", "voicing.psub_pa=nan"],
        r"voicing\.psub_pa.*finite",
    ),
    (
        "set-no-equals",
        {},
        ["voicing", "coarse", "--out", "{d}/o", "--set", "solid.nu"],
        r"--set 'solid\.nu'.*section\.key=value",
    ),
    ("set-no-section", {}, ["voicing", "coarse", "--out", "{d}/o", "--set", "nu=0.4"], r"--set 'nu=0\.4'"),
    ("law-name", {}, ["voicing", "coarse", "--out", "{d}/o", "--set", "solid.law=mooney"], r"solid\.law"),
    ("ser-form-name", {}, ["voicing", "coarse", "--out", "{d}/o", "--set", "damage.ser_form=eq9"], r"damage\.ser_form"),
    (
        "ser-form-law",
        {},
        ["voicing", "reference", "--out", "{d}/o", "--set", "solid.law=neo-hookean"],
        r"ser_form.*svk",
    ),
    ("measure-name", {}, ["voicing", "coarse", "--out", "{d}/o", "--set", "tissue.measure=impact"], r"tissue\.measure"),
    ("k-from-name", {}, ["voicing", "coarse", "--out", "{d}/o", "--set", "tissue.K_from=medium"], r"tissue\.K_from"),
    (
        "solver-name",
        {},
        ["voicing", "coarse", "--out", "{d}/o", "--set", "solver.linear_solver=magic"],
        r"linear_solver",
    ),
    (
        "contact-step-name",
        {},
        ["voicing", "coarse", "--out", "{d}/o", "--set", "solver.contact_step=quadratic"],
        r"solver\.contact_step",
    ),
    (
        "contact-name",
        {},
        ["voicing", "coarse", "--out", "{d}/o", "--set", "contact.distribution=smeared"],
        r"distribution",
    ),
    ("window-name", {}, ["voicing", "coarse", "--out", "{d}/o", "--set", "acoustics.window=hann"], r"window"),
    (
        "t-final-negative",
        {},
        ["voicing", "coarse", "--out", "{d}/o", "--set", "tissue.t_final_h=-1"],
        r"tissue\.t_final_h = -1",
    ),
    ("beta-range", {}, ["voicing", "coarse", "--out", "{d}/o", "--set", "time.beta=0.1"], r"time\.beta = 0\.1"),
    (
        "mu-range",
        {},
        ["voicing", "coarse", "--out", "{d}/o", "--set", "swelling.mu_cover=0"],
        r"swelling\.mu_cover = 0",
    ),
    ("probes-not-list", {}, ["voicing", "coarse", "--out", "{d}/o", "--set", "output.probes=3"], r"output\.probes"),
    (
        "probe-out-of-mesh",
        {},
        ["voicing", "coarse", "--out", "{d}/o", "--set", "output.probes=[99999]"],
        r"output\.probes.*99999",
    ),
    (
        "probe-negative",
        {},
        ["voicing", "coarse", "--out", "{d}/o", "--set", "output.probes=[-1]"],
        r"output\.probes.*-1",
    ),
    # --- the CLI's own arguments go through the same checks, in the user's units
    (
        "psub-negative",
        {},
        ["voicing", "coarse", "--out", "{d}/o", "--psub", "-100"],
        r"-100(\.0)? .*Pa|voicing\.psub_pa = -100",
    ),
    ("psub-too-high", {}, ["voicing", "coarse", "--out", "{d}/o", "--psub", "40000"], r"40000.*out of range"),
    ("steps-zero", {}, ["voicing", "coarse", "--out", "{d}/o", "--steps", "0"], r"time\.n_steps = 0 is out of range"),
    (
        "steps-huge",
        {},
        ["voicing", "coarse", "--out", "{d}/o", "--steps", "10000000000"],
        r"time\.n_steps.*out of range",
    ),
    ("workers-negative", {}, ["growth-rate", "coarse", "--out", "{d}/o", "--workers", "-1"], r"--workers -1"),
    (
        "sweep-workers-zero",
        {},
        ["sweep", "coarse", "--vary", "solid.nu=0.4", "--out", "{d}/o", "--workers", "0"],
        r"--workers 0",
    ),
    (
        "scheduler-not-an-address",
        {},
        ["growth-rate", "coarse", "--out", "{d}/o", "--scheduler", "localhost"],
        r"scheduler = 'localhost' is not a scheduler address",
    ),
    (
        "execution-workers-negative",
        {},
        ["sweep", "coarse", "--vary", "solid.nu=0.4", "--out", "{d}/o", "--set", "execution.workers=-1"],
        r"execution\.workers",
    ),
    (
        "sweep-over-execution",
        {},
        ["sweep", "coarse", "--vary", "execution.workers=1,2", "--out", "{d}/o"],
        r"where runs go",
    ),
    # --- output places
    ("out-empty", {}, ["voicing", "coarse", "--out", ""], r"--out is empty"),
    ("out-is-file", {"f": "x"}, ["voicing", "coarse", "--out", "{d}/f"], r"--out .*f'? is a file"),
    ("out-below-file", {"f": "x"}, ["voicing", "coarse", "--out", "{d}/f/sub"], r"below the file"),
    (
        "out-unwritable",
        {},
        ["voicing", "coarse", "--out", "/proc/vfedema-test"],
        r"/proc/vfedema-test.*(cannot be created|not writable)",
    ),
    ("tissue-out-is-file", {"f": "x"}, ["tissue", "coarse", "--out", "{d}/f"], r"is a file"),
    ("sweep-out-is-file", {"f": "x"}, ["sweep", "coarse", "--vary", "solid.nu=0.4", "--out", "{d}/f"], r"is a file"),
    (
        "mesh-out-extension",
        {},
        ["mesh", "m5", "--nz", "4", "--size-factor", "3", "-o", "{d}/m.xyz"],
        r"\.xyz.*(\.msh|formats)",
    ),
    # --- meshes
    ("mesh-info-missing", {}, ["mesh", "info", "{d}/none.msh"], r"none\.msh.*does not exist"),
    ("mesh-info-dir", {"m.msh/x": ""}, ["mesh", "info", "{d}/m.msh"], r"m\.msh.*directory"),
    ("mesh-info-garbage", {"m.msh": "hello\n"}, ["mesh", "info", "{d}/m.msh"], r"m\.msh"),
    (
        "mesh-source-missing",
        {},
        ["voicing", "coarse", "--out", "{d}/o", "--set", "mesh.source={d}/none.msh"],
        r"none\.msh",
    ),
    (
        "mesh-source-garbage",
        {"m.msh": "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n"},
        ["voicing", "coarse", "--out", "{d}/o", "--set", "mesh.source={d}/m.msh"],
        r"m\.msh",
    ),
    ("static-mesh-missing", {}, ["static", "--mesh", "{d}/none.msh"], r"none\.msh"),
    ("static-nu", {}, ["static", "--nu", "0.7"], r"nu.*0\.7"),
    ("static-mu", {}, ["static", "--mu-cover", "-1"], r"mu.*-1"),
    # --- swelling fields
    (
        "swelling-missing",
        {},
        ["voicing", "coarse", "--out", "{d}/o", "--set", "swelling.file={d}/none.npy"],
        r"none\.npy.*does not exist",
    ),
    (
        "swelling-dir",
        {"s.npy/x": ""},
        ["voicing", "coarse", "--out", "{d}/o", "--set", "swelling.file={d}/s.npy"],
        r"s\.npy.*directory",
    ),
    (
        "swelling-pickled",
        {"s.npy": "PICKLED"},
        ["voicing", "coarse", "--out", "{d}/o", "--set", "swelling.file={d}/s.npy"],
        r"s\.npy.*(pickle|numeric)",
    ),
    (
        "swelling-text",
        {"s.npy": "1.0 1.0 1.0\n"},
        ["voicing", "coarse", "--out", "{d}/o", "--set", "swelling.file={d}/s.npy"],
        r"s\.npy",
    ),
    (
        "swelling-size",
        {"s.npy": _npy(np.ones(10))},
        ["voicing", "coarse", "--out", "{d}/o", "--set", "swelling.file={d}/s.npy"],
        r"10 values",
    ),
    (
        "swelling-negative",
        {"s.npy": _npy(-np.ones(COARSE_CELLS))},
        ["voicing", "coarse", "--out", "{d}/o", "--set", "swelling.file={d}/s.npy"],
        r"finite and > 0",
    ),
    (
        "swelling-nan",
        {"s.npy": _npy(np.full(COARSE_CELLS, np.nan))},
        ["voicing", "coarse", "--out", "{d}/o", "--set", "swelling.file={d}/s.npy"],
        r"finite and > 0",
    ),
    (
        "swelling-h5-garbage",
        {"s.h5": b"\x89HDF\r\n\x1a\n" + b"\0" * 40},
        ["voicing", "coarse", "--out", "{d}/o", "--set", "swelling.file={d}/s.h5"],
        r"s\.h5.*HDF5",
    ),
    (
        "swelling-h5-text",
        {"s.h5": "not hdf5\n"},
        ["voicing", "coarse", "--out", "{d}/o", "--set", "swelling.file={d}/s.h5"],
        r"s\.h5.*HDF5",
    ),
    # --- plots and reports
    ("plot-empty-dir", {"x/.keep": ""}, ["plot", "{d}/x"], r"no .*progress\.h5|nothing to plot"),
    ("plot-missing-dir", {}, ["plot", "{d}/none"], r"none.*does not exist"),
    ("plot-corrupt-store", {"x/progress.h5": "garbage\n"}, ["plot", "{d}/x"], r"progress\.h5.*HDF5"),
    ("plot-corrupt-sweep", {"x/sweep.json": "{not json"}, ["plot", "{d}/x"], r"sweep\.json.*JSON"),
    ("reproduce-only", {}, ["reproduce", "--out", "{d}/o", "--only", "paper-vd-fastest"], r"paper-vd-fastest"),
    ("config-show-unknown", {}, ["config", "show", "nosuchpreset"], r"nosuchpreset"),
    ("config-show-bad-set", {}, ["config", "show", "paper", "--set", "solid.nu=2"], r"solid\.nu = 2"),
    # --- sweeps
    ("sweep-axis-syntax", {}, ["sweep", "coarse", "--vary", "solid.nu", "--out", "{d}/o"], r"solid\.nu"),
    ("sweep-axis-key", {}, ["sweep", "coarse", "--vary", "solid.nuu=0.4,0.45", "--out", "{d}/o"], r"solid\.nuu"),
    ("sweep-axis-zero-step", {}, ["sweep", "coarse", "--vary", "solid.nu=0.4:0.45:0", "--out", "{d}/o"], r"step"),
    (
        "sweep-axis-twice",
        {},
        ["sweep", "coarse", "--vary", "solid.nu=0.4", "--vary", "solid.nu=0.45", "--out", "{d}/o"],
        r"solid\.nu",
    ),
    ("sweep-axis-range", {}, ["sweep", "coarse", "--vary", "solid.nu=0.4,0.7", "--out", "{d}/o"], r"solid\.nu = 0\.7"),
    (
        "sweep-corrupt-point",
        {"o/points/0000/point.json": "{bad"},
        ["sweep", "coarse", "--vary", "solid.nu=0.4", "--out", "{d}/o"],
        r"point\.json.*JSON",
    ),
    # --- tissue runs
    (
        "tissue-store-corrupt",
        {"o/tissue.h5": "garbage\n"},
        ["tissue", "coarse", "--out", "{d}/o", "--resume"],
        r"tissue\.h5.*HDF5",
    ),
    # --- the tissue-time integrator and its convergence study
    (
        "integrator-unknown",
        {},
        ["tissue", "coarse", "--out", "{d}/o", "--set", "tissue.integrator=rk4"],
        r"tissue\.integrator",
    ),
    ("tissue-tol-zero", {}, ["tissue", "coarse", "--out", "{d}/o", "--set", "tissue.tol=0"], r"tissue\.tol"),
    (
        "error-norm-unknown",
        {},
        ["tissue", "coarse", "--out", "{d}/o", "--set", "tissue.error_norm=l2"],
        r"tissue\.error_norm",
    ),
    ("convergence-levels-empty", {}, ["convergence", "coarse", "--out", "{d}/o", "--levels", ""], r"--levels"),
    (
        "tissue-time-levels-empty",
        {},
        ["convergence", "coarse", "--in", "tissue-time", "--out", "{d}/o", "--levels", ""],
        r"--levels.*tissue\.dmu_max",
    ),
    (
        "tissue-time-level-negative",
        {},
        ["convergence", "coarse", "--in", "tissue-time", "--out", "{d}/o", "--levels", "0.05,-0.01,0.02"],
        r"--levels.*> 0",
    ),
    (
        "tissue-time-times-past-the-end",
        {},
        ["convergence", "coarse", "--in", "tissue-time", "--out", "{d}/o", "--times", "0.5"],
        r"--times.*t_final_h",
    ),
    (
        "tissue-time-times-nan",
        {},
        ["convergence", "coarse", "--in", "tissue-time", "--out", "{d}/o", "--times", "nan"],
        r"finite",
    ),
    (
        "growth-error-bars-not-bool",
        {},
        ["growth-rate", "coarse", "--out", "{d}/o", "--set", "growth.error_bars=maybe"],
        r"growth\.error_bars",
    ),
]


def _write(d, files):
    for name, content in files.items():
        p = d / name
        p.parent.mkdir(parents=True, exist_ok=True)
        if content == "PICKLED":
            content = _pickled_npy()
        if isinstance(content, bytes):
            p.write_bytes(content)
        else:
            p.write_text(content)


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_bad_input(case, tmp_path, capsys, monkeypatch):
    name, files, argv, pattern = case
    monkeypatch.chdir(tmp_path)
    _write(tmp_path, files)
    argv = [a.replace("{d}", str(tmp_path)) for a in argv]
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's own usage errors
        code = exc.code
    err = capsys.readouterr().err
    assert code not in (0, None), f"{name}: accepted ({argv})"
    assert "Traceback" not in err, err
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    assert lines, f"{name}: no message"
    msg = lines[-1]
    assert re.search(pattern, msg), f"{name}: message {msg!r} does not match {pattern!r}"
    assert not (tmp_path / "o" / "summary.json").exists(), f"{name}: a result was written"


def test_battery_size():
    assert len(CASES) >= 60


def _strict_json(path):
    import json

    def no_constant(name):
        raise AssertionError(f"{path} holds {name}, which is not JSON")

    return json.loads(path.read_text(), parse_constant=no_constant)


def test_relative_extends_resolves_from_the_files_directory(tmp_path, monkeypatch):
    from vfedema.config import load_config

    (tmp_path / "cfg").mkdir()
    (tmp_path / "cfg" / "base.toml").write_text('extends = "coarse"\n[solid]\nnu = 0.42\n')
    (tmp_path / "cfg" / "case.toml").write_text('extends = "base.toml"\n[tissue]\nK = 2e-6\n')
    monkeypatch.chdir(tmp_path)  # not the files' directory
    cfg = load_config(tmp_path / "cfg" / "case.toml")
    assert (cfg.solid.nu, cfg.tissue.K, cfg.mesh.nz) == (0.42, 2e-6, 8)


def test_resume_in_an_empty_directory_says_it_starts_a_new_run(tmp_path, capsys):
    code = main(
        [
            "tissue",
            "coarse",
            "--out",
            str(tmp_path / "o"),
            "--resume",
            "--no-progress",
            "--set",
            f"swelling.file={tmp_path}/none.npy",
        ]
    )
    err = capsys.readouterr().err
    assert code == 2 and "starting a new one" in err and "none.npy" in err


def test_no_flow_is_a_status_not_a_number(tmp_path, capsys):
    """p_sub = 0: the run completes, says there is no voice, and F0 and SPL are null with
    a reason (not an SPL of -5926 dB); the summary is strict JSON."""
    code = main(
        [
            "voicing",
            "coarse",
            "--out",
            str(tmp_path / "o"),
            "--psub",
            "0",
            "--steps",
            "200",
            "--no-progress",
            "--set",
            "output.field_every=0",
        ]
    )
    assert code == 0
    s = _strict_json(tmp_path / "o" / "summary.json")
    assert s["voice"] == "no flow" and s["f0_hz"] is None and s["spl_db"] is None
    assert "undefined" in s["undefined"]["spl_db"]
    assert "no flow" in capsys.readouterr().out


def test_internal_errors_show_a_traceback_and_say_so(monkeypatch, capsys):
    with pytest.raises(Exception, match="solid.nu = 2"):  # --debug: a user's error raises, with its traceback
        main(["--debug", "config", "show", "paper", "--set", "solid.nu=2"])
    import vfedema.config as config

    def broken(*a, **k):
        raise ZeroDivisionError("boom")

    monkeypatch.setattr(config, "show_config", broken)
    assert main(["config", "show", "paper"]) == 1
    err = capsys.readouterr().err
    assert "Traceback" in err and "ZeroDivisionError" in err and "bug in vfedema" in err
