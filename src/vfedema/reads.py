"""Which configuration keys each analysis reads.

A configuration holds every section, but each analysis reads only some of them: a
voicing run of its own never reads ``[tissue]`` or ``[modes]``, the growth-rate analysis
never reads the compensation search, a tissue run with the Euler integrator never reads
``tissue.tol``. A sweep over a key its analysis never reads would run the same point
again and again (:func:`vfedema.sweep.run_sweep` refuses it), and a ``--set`` of one
changes nothing (the CLI says so). What is not listed here counts as read: a key is
called unread only where the code that runs the analysis is known not to look at it.
"""

from __future__ import annotations

# the analyses, as ``vfedema sweep --analysis`` names them, and how messages name them
ANALYSES = {
    "voicing": "a voicing run",
    "growth-rate": "the growth-rate analysis",
    "tissue": "a tissue run",
    "modes": "the growth-mode analysis",
}

# sections an analysis never reads
_UNREAD_SECTIONS = {
    "voicing": ("tissue", "compensation", "growth", "modes", "schedule"),
    "growth-rate": ("compensation", "modes", "schedule"),
    "tissue": ("modes",),
    "modes": ("compensation", "schedule"),
}
# of [tissue], the keys an analysis reads where it reads only some: the growth-rate
# analysis its measure and the cover's healing rate (K = (lambda + H) / D), the
# growth-mode analysis its measure and each layer's K and H
_TISSUE_KEYS_READ = {
    "growth-rate": ("measure", "H", "H_cover"),
    "modes": ("measure", "K", "K_cover", "K_body", "H", "H_cover", "H_body"),
}
# single keys an analysis never reads, and why
_UNREAD_KEYS = {
    "voicing": {"voicing.start": "a voicing run of its own starts at rest"},
}
# keys only the tissue run's adaptive integrator reads
ADAPTIVE_ONLY = ("tissue.tol", "tissue.error_norm", "tissue.corrector", "tissue.safety", "tissue.early_reject")


def unread(cfg, analysis: str, key: str) -> str | None:
    """Why ``analysis`` (a key of ``ANALYSES``) of the configuration ``cfg`` never
    reads ``key`` (``section.name``), or None if it reads it (or may). The execution keys
    say where runs go, not what they compute, and count as read."""
    if analysis not in ANALYSES:
        raise ValueError(f"unknown analysis {analysis!r}; expected one of {sorted(ANALYSES)}")
    section, _, name = key.partition(".")
    if section in _UNREAD_SECTIONS[analysis]:
        return f"it never reads [{section}]"
    if section == "tissue" and analysis in _TISSUE_KEYS_READ and name not in _TISSUE_KEYS_READ[analysis]:
        return f"of [tissue] it reads only {', '.join(_TISSUE_KEYS_READ[analysis])}"
    if key in _UNREAD_KEYS.get(analysis, {}):
        return _UNREAD_KEYS[analysis][key]
    if analysis == "tissue":
        tp = cfg.tissue
        if section == "growth" and not tp.K_from:
            return "it reads [growth] only with tissue.K_from set, for the growth-rate analysis that gives K"
        if key == "tissue.K" and tp.K_from:
            return f"tissue.K_from = {tp.K_from!r}: K comes from the growth-rate analysis"
        if key in ADAPTIVE_ONLY and tp.integrator != "adaptive":
            return f"only the adaptive integrator reads it, and tissue.integrator = {tp.integrator!r}"
    return None


def readers(cfg, key: str) -> list[str]:
    """The analyses that read ``key`` in the configuration ``cfg``."""
    return [a for a in ANALYSES if unread(cfg, a, key) is None]


def unread_message(cfg, analysis: str, key: str, *, commands: bool = False) -> str | None:
    """``unread`` as a sentence naming the analysis and those that do read the key
    (as a sweep's ``--analysis NAME``, or with ``commands`` as ``vfedema NAME``), or None
    if ``analysis`` reads it."""
    why = unread(cfg, analysis, key)
    if why is None:
        return None
    how = "vfedema {}" if commands else "--analysis {}"
    others = [f"{ANALYSES[a]} ({how.format(a)})" for a in readers(cfg, key)]
    listed = " and ".join([", ".join(others[:-1]), others[-1]] if len(others) > 1 else others)
    who = f"; {listed} {'reads' if len(others) == 1 else 'read'} it" if others else ""
    return f"{ANALYSES[analysis]} never reads {key} ({why}){who}"
