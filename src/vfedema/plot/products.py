"""What a finished run leaves for people to see and hear: the hooks :mod:`vfedema.api`
calls once a run's results are saved (the run itself writes ``voice.wav`` and
``voicing.xdmf``, :mod:`vfedema.voicing.case`). Never called inside the time loop.

* :func:`voicing_products` ``voicing.xdmf``, figures and ``mid_section.gif`` (if
  ``figures``), ``index.html``
* :func:`tissue_products`  ``voice_over_time.wav``, the tissue figures and
  ``swelling_maps.gif`` (if ``figures``), ``index.html``

``figures`` follows ``output.figures``: "auto" makes them for a single voicing run
(CLI ``vfedema voicing``, :func:`vfedema.api.run_voicing_case`) and a tissue run, not
for the runs of a sweep; "always" also there; "never" not at all. The runs inside
compensation and the growth-rate analysis write no files, so none of this happens there.
A product that fails is logged, not raised: the run's results are already saved, and
``vfedema plot DIR`` makes the figures again.
"""

from __future__ import annotations

import logging
from pathlib import Path

log = logging.getLogger(__name__)


def figures_wanted(output, *, in_sweep: bool = False) -> bool:
    """Whether a run makes its figures: ``output.figures`` for a single run or a sweep's."""
    return output.figures == "always" or (output.figures == "auto" and not in_sweep)


def _try(what: str, fn, *args, **kw):
    try:
        return fn(*args, **kw)
    except Exception as exc:  # noqa: BLE001 - the run's results are saved; say what is missing
        log.warning("%s failed (%s: %s); `vfedema plot` remakes it", what, type(exc).__name__, exc)
        return None


def voicing_products(run_dir: str | Path, *, figures: bool = True, fmt: str = "png", xdmf: bool = True) -> list[Path]:
    """``voicing.xdmf`` (if ``xdmf``: the run itself writes it, so a caller right after
    the run passes False), the figures and animation (if ``figures``) and ``index.html``
    of the voicing run saved in ``run_dir``; returns the files written."""
    from ..io.voicing_xdmf import write_voicing_xdmf
    from .page import write_voicing_page

    run_dir = Path(run_dir)
    files = [write_voicing_xdmf(run_dir / "voicing.h5")] if xdmf else []
    if figures:
        from .animations import animate_mid_section
        from .voicing import load_run, plot_voicing_figures

        d = load_run(run_dir)
        files += _try("voicing figures", plot_voicing_figures, run_dir, fmt, d) or []
        gif = _try("mid_section.gif", animate_mid_section, run_dir, None, d)
        files += [gif] if gif else []
    files.append(write_voicing_page(run_dir, fmt))
    return files


def tissue_products(run_dir: str | Path, *, figures: bool = True) -> list[Path]:
    """``voice_over_time.wav`` (if the run's ``output.audio``), the tissue figures and
    ``swelling_maps.gif`` (if ``figures``) and ``index.html`` of the tissue run in
    ``run_dir``; returns the files written."""
    from ..voicing.sound import write_voice_over_time
    from .page import write_tissue_page

    run_dir = Path(run_dir)
    files = []
    wav = _try("voice_over_time.wav", write_voice_over_time, run_dir)
    clips = None
    if wav:
        files.append(wav[0])
        clips = wav[1]
    if figures:
        from .tissue import plot_tissue_run  # the tissue figures and swelling_maps.gif

        files += _try("tissue figures", plot_tissue_run, run_dir) or []
    page = _try("index.html", write_tissue_page, run_dir, clips)  # never masks why a run stopped
    return files + ([page] if page else [])


def plot_run(run_dir: str | Path, fmt: str = "png") -> list[Path]:
    """``vfedema plot DIR``: the figures of whatever run ``run_dir`` holds: a voicing run
    (``voicing.h5``: its figures, ``mid_section.gif``, ``voicing.xdmf``, ``index.html``),
    a tissue run (Figs. 3-9 style and ``swelling_maps.gif``) or a sweep (``sweep.png``);
    ``fmt``: "png" or "svg". Returns the files."""
    from .tissue import plot_tissue_run

    if (Path(run_dir) / "voicing.h5").exists():
        return voicing_products(run_dir, figures=True, fmt=fmt)
    return plot_tissue_run(run_dir, fmt)
