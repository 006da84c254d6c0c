"""The report driver: run the stages on a model, write the report, return what happened."""

from __future__ import annotations

import sys
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..io.fileio import atomic_write_text, json_ready, recording, write_json
from ..model.symbolic_model import Model
from ..util import interrupt
from .context import ReportContext, Stage, StageSkipped
from .document import Section, render_html, render_markdown

__all__ = ["ReportResult", "check_writable", "run_report"]


@dataclass(frozen=True)
class ReportResult:
    """What a report run produced.

    Attributes
    ----------
    out : pathlib.Path
        The report folder (``index.html``, ``report.md``, ``data/``, ``figures/``).
    sections : tuple of Section
        The rendered sections, in order, with their status and time.
    summary : dict
        The content of ``data/summary.json``.
    results : dict
        Stage key -> typed result of every stage whose computation finished.
    failed : tuple of str
        Keys of the stages that failed (the others ran).
    interrupted : str or None
        Key of the stage during which the run was interrupted (Ctrl-C); the later stages did
        not run, the finished ones were written.
    seconds : float
        Wall-clock time of the run [s].
    """

    out: Path
    sections: tuple[Section, ...]
    summary: dict[str, Any]
    results: dict[str, Any] = field(repr=False)
    failed: tuple[str, ...]
    interrupted: str | None
    seconds: float

    @property
    def ok(self) -> bool:
        """True if every stage ran (ok or skipped)."""
        return not self.failed and self.interrupted is None

    @property
    def exit_code(self) -> int:
        """The command line's exit status: 130 interrupted (143 terminated by SIGTERM), 1 a
        stage failed, else 0."""
        return interrupt.exit_status() if self.interrupted else 1 if self.failed else 0

    @property
    def index_html(self) -> Path:
        """The self-contained HTML report."""
        return self.out / "index.html"

    @property
    def report_md(self) -> Path:
        """The Markdown report."""
        return self.out / "report.md"

    @property
    def summary_json(self) -> Path:
        """The headline numbers and every sentence with its data."""
        return self.out / "data" / "summary.json"


def check_writable(out: str | Path) -> None:
    """Create ``out`` if needed and check that files can be written in it.

    Raises
    ------
    ValueError
        With the reason, if not.
    """
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".casice-write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise ValueError(f"cannot write to the output folder {out}: {exc.strerror}") from None
    for sub in ("data", "figures"):
        if (out / sub).exists() and not (out / sub).is_dir():
            raise ValueError(f"cannot write the report into {out}: {out / sub} is a file, "
                             "where the report keeps its folder of that name")


#: The report's record of the files it wrote (relative paths), so that a later run over the same
#: folder removes its own stale files and touches nothing else.
MANIFEST = "casice-manifest.json"


def _update_manifest(out: Path, files: set[Path]) -> list[str]:
    """Write the manifest of this run (``files``: what it wrote); remove the previous run's
    files this run did not rewrite (only files the previous manifest lists). Returns the
    removed paths."""
    import json

    root = out.resolve()
    written = {p.relative_to(root).as_posix() for p in files
               if p.is_relative_to(root) and p.name != MANIFEST}
    old: set[str] = set()
    try:
        old = set(json.loads((out / MANIFEST).read_text(encoding="utf-8")).get("files", []))
    except (OSError, ValueError, AttributeError):
        pass  # no earlier report here (or an unreadable manifest): nothing of it to remove
    removed = []
    for rel in sorted(old - written):
        p = out / rel
        if ".." in Path(rel).parts or not p.is_file():
            continue
        p.unlink()
        removed.append(rel)
    atomic_write_text(out / MANIFEST, json.dumps({"files": sorted(written)}, indent=1))
    return removed


def _short(title: str) -> str:
    head, _, rest = title.partition(". ")
    return rest if (head.isdigit() or (len(head) == 1 and head.isupper())) and rest else title


#: Stages whose sections are reference material: rendered in the appendix, after the main
#: flow (they still run in the stage order, as later stages read their results).
APPENDIX: tuple[str, ...] = ("derivatives", "textbook", "thesis_method")


def _arrange(sections: list[Section]) -> tuple[list[Section], str | None]:
    """The sections in reading order (main flow, then the appendix: reference stages, the
    glossary, the performance table), renumbered (1, 2, ... then A, B, ...); and the key of
    the appendix's first section."""
    main = [s for s in sections if s.key not in APPENDIX and s.key not in ("performance",
                                                                              "glossary")]
    app = ([s for k in APPENDIX for s in sections if s.key == k]
           + [s for s in sections if s.key in ("glossary", "performance")])
    for i, s in enumerate(main, start=1):
        s.title = f"{i}. {_short(s.title)}"
    for i, s in enumerate(app):
        s.title = f"{chr(ord('A') + i)}. {_short(s.title)}"
    return main + app, (app[0].key if app else None)


def _glossary_section() -> Section:
    from ..util.glossary import GLOSSARY

    sec = Section("glossary", "Glossary")
    sec.p("The terms of the first page and the explorer (also `docs/glossary.md`).")
    for term, text in GLOSSARY:
        sec.p(f"**{term}.** {text}")
    return sec


def _key_findings(summary: dict[str, Any], sections: Sequence[Section]) -> list[Any]:
    """The key findings from the summary's numbers, each linked to its section (topics whose
    section did not run are left out)."""
    from .document import KeyFinding
    from .findings import SECTION, TOPICS, numbers_from_summary
    from .prose import finding

    titles = {s.key: s.title for s in sections if s.status == "ok"}
    nums = numbers_from_summary(summary)
    out = []
    for topic in TOPICS:
        key = SECTION[topic]
        if topic not in nums or key not in titles:
            continue
        try:
            sent = finding(topic, nums[topic])
        except (KeyError, TypeError, ValueError, IndexError):  # a summary without its numbers
            continue
        out.append(KeyFinding(sent, key, _short(titles[key])))
    return out


def run_report(model: Model, out: str | Path, *, quick: bool = False,
               progress: Callable[[str], None] | None = None, aircraft_class: str = "II-L",
               category: str = "B", build_seconds: float | None = None,
               stages: Sequence[Stage] | None = None) -> ReportResult:
    """Run the icing study on a model and write it as a report.

    Every stage computes its results, then writes its data files, figures and section. A
    failing stage is reported in its section and the others still run; Ctrl-C during a stage
    stops the run, and the stages finished so far are written. Every file is written
    atomically. (Under the command line's :mod:`casice.util.interrupt` handler the process ends
    within its grace period after Ctrl-C, so the closing ``summary.json``, ``report.md`` and
    ``index.html`` of an interrupted run may be missing or the previous run's; the finished
    stages' files are on disk, and ``report.md`` is rewritten after every stage, so it always
    accounts for the stages finished so far.)

    Parameters
    ----------
    model
        The model to study (:func:`casice.build_model`).
    out
        Report folder; created if missing.
    quick
        Coarse grids (about half the run time; for tests and previews).
    progress
        Called with one line of progress at a time (default: silent).
    aircraft_class, category
        MIL-F-8785C class and flight-phase category for the handling-qualities grading.
    build_seconds
        Time the caller spent building the model [s], listed in the performance table.
    stages
        The stages to run (default :data:`casice.report.stages.STAGES`).

    Returns
    -------
    ReportResult
        Status of every stage, the summary and the typed results; ``exit_code`` is the CLI's.

    Raises
    ------
    ValueError
        ``out`` cannot be written, or an unknown class or category.
    """
    from ..hq.grading import CATEGORIES, CLASSES
    from ..io.tables import markdown_table
    from ..util.version import __version__
    from . import stages as stages_mod
    from .prose import grading_basis

    if aircraft_class not in CLASSES:
        raise ValueError(f"unknown aircraft class {aircraft_class!r}; valid: {', '.join(CLASSES)}")
    if category not in CATEGORIES:
        raise ValueError(f"unknown category {category!r}; valid: {', '.join(CATEGORIES)}")
    t_all = time.perf_counter()
    out = Path(out)
    check_writable(out)
    rec = recording()
    written = rec.__enter__()  # every file this run writes (its manifest)
    say = progress or (lambda msg: None)
    stage_list = list(stages_mod.STAGES if stages is None else stages)
    ctx = ReportContext(model, out, bool(quick), aircraft_class, category, log=say)
    summary: dict[str, Any] = {"aircraft": model.aircraft.name,
                               "configuration": model.describe(), "quick": ctx.quick,
                               "aircraft_class": aircraft_class, "category": category}
    sections: list[Section] = []
    failed: list[str] = []
    skipped: dict[str, str] = {}  # stage key -> why it does not apply (one line)
    interrupted: str | None = None
    n = len(stage_list)
    say(f"casice report: {model.describe()} -> {out}/")
    for i, st in enumerate(stage_list, start=1):
        sec = Section(st.key, st.title)
        sections.append(sec)
        if interrupted:
            sec.status = "not run"
            sec.p("The run was interrupted before this stage.")
            continue
        say(f"[{i}/{n}] {_short(st.title)} ...")
        t0 = time.perf_counter()
        phase = "compute"
        try:
            result = st.compute(ctx)
            ctx.results[st.key] = result
            phase = "write"
            st.write(ctx, result, sec)
            if st.summary is not None:
                summary.update(st.summary(ctx, result))
        except StageSkipped as exc:
            sec.status = "skipped"
            skipped[st.key] = str(exc)
            sec.p(f"This stage does not apply: {exc}")
        except KeyboardInterrupt:
            sec.status = "interrupted"
            sec.p("The run was interrupted (Ctrl-C) during this stage; "
                  + ("nothing of it was written." if phase == "compute" else
                     "some of its files may have been written."))
            interrupted = st.key
        except Exception as exc:  # a failing stage is reported, the others still run
            if interrupt.pending() is not None:  # an interrupt CasADi turned into an error
                sec.status = "interrupted"
                sec.p("The run was interrupted (Ctrl-C) during this stage.")
                interrupted = st.key
                sec.seconds = time.perf_counter() - t0
                say(f"      {sec.status} ({sec.seconds:.1f} s)")
                continue
            sec.status = "failed"
            sec.p(f"This stage failed: {type(exc).__name__}: {exc}")
            sec.pre("".join(traceback.format_exception(exc)[-6:]))
            failed.append(st.key)
        sec.seconds = time.perf_counter() - t0
        say(f"      {sec.status} ({sec.seconds:.1f} s)"
            + (f": {skipped[st.key]}" if st.key in skipped else ""))
        if not interrupted and i < n:
            # an account of the finished stages after each one (plain text, fast): an
            # interrupt that ends the process before the closing documents leaves it
            atomic_write_text(out / "report.md", render_markdown(
                f"casice icing study: {model.aircraft.title} (partial: {i} of {n} stages)",
                [model.describe() + "."], sections))
    perf = Section("performance", f"{n + 1}. Performance of this run")
    rows = []
    if build_seconds is not None:
        rows.append({"stage": "build the model", "status": "ok", "seconds": build_seconds})
    rows += [{"stage": s.title, "status": s.status, "seconds": s.seconds} for s in sections]
    rows.append({"stage": "total", "status": "", "seconds": time.perf_counter() - t_all})
    perf.p("Wall-clock time of each stage on this machine (Python " + sys.version.split()[0]
           + "). `--quick` runs coarse grids for tests.")
    perf.table(markdown_table(rows, ["stage", "status", "seconds"], ["stage", "status", "s"], 3))
    ctx.write_csv("timings.csv", rows)
    sections.append(_glossary_section())
    sections.append(perf)
    sections, appendix_from = _arrange(sections)
    summary["stages"] = {s.key: s.status for s in sections}
    summary["timings_s"] = {s.key: s.seconds for s in sections}
    summary["failed_stages"] = failed
    summary["skipped_stages"] = skipped
    summary["interrupted_stage"] = interrupted
    title = f"casice icing study: {model.aircraft.title}"
    basis = grading_basis(aircraft_class, category)
    summary["icing_model"] = model.icing_model
    intro = [f"{model.describe()}. Generated by casice {__version__}"
             f"{' (quick run)' if ctx.quick else ''}.", basis,
             "New to the terms (Level, CAP, n/alpha, the flight-phase categories, ice time, "
             "fallback, the channels)? See the [glossary](#glossary) (also "
             "`docs/glossary.md`).",
             "Every table behind every figure is in `data/`; the headline numbers are in "
             "`data/summary.json`; reference material (derivatives, textbook checks, the "
             "thesis's method, timings) is in the appendix."]
    findings = _key_findings(json_ready(summary), sections)
    summary["findings"] = [{"topic": f.sentence.data["topic"], "section": f.key,
                            **f.sentence.to_dict()} for f in findings]
    summary["sentences"] = {"intro": [basis.to_dict()],
                            "findings": [f.sentence.to_dict() for f in findings],
                            **{s.key: [x.to_dict() for x in s.sentences] for s in sections
                               if s.sentences}}
    summary = json_ready(summary)
    write_json(ctx.data_dir / "summary.json", summary)
    atomic_write_text(out / "report.md", render_markdown(title, intro, sections, findings,
                                                         appendix_from))
    atomic_write_text(out / "index.html", render_html(title, intro, sections, findings,
                                                      appendix_from))
    rec.__exit__(None, None, None)
    _update_manifest(out, written)
    return ReportResult(out, tuple(sections), summary, ctx.results, tuple(failed), interrupted,
                        time.perf_counter() - t_all)
