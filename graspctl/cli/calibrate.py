"""`graspctl calibrate-fsr` and `graspctl tare`: thin commands over graspctl.calibration.

Over ~500 lines because the two commands share their helpers (pads parsing, writable check,
--json output, serial port listing) and each option carries its help text; splitting them would
put one command's helpers in another's module.
"""

from __future__ import annotations

import contextlib
import enum
import json
import math
import os
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from graspctl.cli.common import MAX_SEED, guarded
from graspctl.errors import CalibrationError, GraspctlError, SensorAbsentError
from graspctl.paths import data_dir

if TYPE_CHECKING:
    from rich.console import Console
    from rich.table import Table

    # the calibration maths (scipy) loads when a command runs, not for --help
    from graspctl.calibration.fit import PadFit
    from graspctl.calibration.procedure import (
        FsrCalibrationRun,
        PadGuide,
        PadProgress,
        PadSeries,
    )
    from graspctl.rig.base import FsrPads, ReferenceForce, RigClock


class ModelOption(enum.StrEnum):
    """``--model``: graspctl.calibration.fit.MODEL_CHOICES (kept here so --help needs no scipy;
    a test holds the two equal)."""

    auto = "auto"
    linear_counts = "linear_counts"
    linear_conductance = "linear_conductance"
    power_law = "power_law"


def _out_help() -> str:
    # The real default, resolved now ($GRASPCTL_DATA_DIR / $XDG_DATA_HOME are read here).
    return (
        f"Calibration folder; default: {data_dir() / 'calibration'}/<rig>/, the rig's folder in "
        "the user data directory (see graspctl info)."
    )


_JSON_HELP = "Print the result as one JSON document on stdout; everything else goes to stderr."


def register(app: typer.Typer) -> None:
    app.command(
        "calibrate-fsr",
        help=(
            "Calibrate the FSR pads against a reference force, pad by pad: fit a straight line "
            "in counts (the paper), a line in conductance and a power law, choose by held-out "
            "error (or --model), write <out>/fsr.yaml with each pad's formula and units (the old "
            "one is kept as fsr.previous.yaml). Default: the simulated press, with the simulated "
            "hand's pads for --seed. --port: the fsr_stream Arduino (and its HX711, or --gauge); "
            "a port that is not there is reported with the serial ports found."
        ),
    )(calibrate_fsr_cmd)
    app.command(
        "tare",
        help=(
            "Tare the BioTac fingertips: mean of the profile's tare.samples readings per channel, "
            "refused if a finger is touching or a sensor is absent; writes <out>/biotac_tare.yaml "
            "and warns on drift against the previous tare. Default: the simulated rig."
        ),
    )(tare_cmd)


# ----------------------------------------------------------------------------- helpers ---


def parse_pads(text: str | None, option: str = "--pads") -> tuple[str, ...]:
    """Comma-separated finger names (a usage error, exit 2, names the option and the allowed)."""
    from graspctl.frames import FINGERS

    if text is None:
        return FINGERS
    pads = tuple(p.strip().lower() for p in text.split(",") if p.strip())
    what = "pad" if option == "--pads" else "finger"
    if not pads:  # "," or " ": not "all of them" (the default), and no pad would be written
        raise CalibrationError(f"{option}: no {what} named in {text!r}; use: {', '.join(FINGERS)}")
    for p in pads:
        if p not in FINGERS:
            raise CalibrationError(f"{option}: unknown {what} {p!r}; use: {', '.join(FINGERS)}")
    if len(set(pads)) != len(pads):
        raise CalibrationError(f"{option}: a {what} is named twice in {text!r}")
    return pads


def check_writable(out: Path) -> None:
    """Fail before a run, not after it, if the output folder cannot be written."""
    try:
        out.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".write-test-", dir=out)
        os.close(fd)
        os.unlink(probe)
    except OSError as e:
        raise CalibrationError(f"--out {out}: cannot write there: {e.strerror or e}") from None


def save_series(path: Path, series: dict[str, PadSeries]) -> Path | None:
    if not series:
        return None
    import numpy as np

    arrays: dict[str, Any] = {}
    for pad, s in series.items():
        arrays[f"{pad}_stamps_ns"] = s.stamps_ns
        arrays[f"{pad}_counts"] = s.counts
        arrays[f"{pad}_force_n"] = s.force_n
        arrays[f"{pad}_reference_stamps_ns"] = s.reference_stamps_ns
        arrays[f"{pad}_reference_force_n"] = s.reference_force_n
    try:
        np.savez_compressed(path, **arrays)
    except OSError:
        return None
    return path


class OperatorGuide:
    """Prompts the operator pad by pad; with ``yes`` it only prints the instruction."""

    def __init__(self, console: Console, yes: bool, prompt_on_stderr: bool = False) -> None:
        self.console = console
        self.yes = yes
        self.err = prompt_on_stderr  # --json: stdout holds the document and nothing else

    def begin(self, pad: str, instruction: str) -> None:
        self.console.print(f"[bold]{instruction}[/bold]")
        if not self.yes:
            typer.prompt("Enter when ready", default="", show_default=False, err=self.err)

    def rejected(self, pad: str, reason: str) -> bool:
        self.console.print(f"[red]{reason}[/red]")
        if self.yes:
            return False
        return typer.confirm(f"Press pad {pad.upper()} again?", default=True, err=self.err)


class LiveLine:
    """At most 10 refreshes a second (a rich frame costs ~8 ms; docs/architecture.md)."""

    def __init__(self, console: Console, quiet: bool) -> None:
        self.console = console
        self.quiet = quiet
        self._last = 0.0
        self._status: Any = None

    @contextlib.contextmanager
    def running(self) -> Iterator[LiveLine]:
        if self.quiet or not self.console.is_terminal:
            yield self
            return
        with self.console.status("starting") as status:
            self._status = status
            yield self
        self._status = None

    def __call__(self, p: PadProgress) -> None:
        if p.phase in ("done", "rejected"):
            if not self.quiet:
                mark = "ok" if p.phase == "done" else "rejected"
                self.console.print(f"  {p.pad}: {mark}: {p.message} ({p.n_fsr} samples)")
            return
        if self._status is None:
            return
        now = time.monotonic()
        if now - self._last < 0.1:
            return
        self._last = now
        text = (
            f"{p.pad.upper()} {p.phase}: force {p.force_n:6.2f} N  counts {p.counts:4d}  "
            f"peak {p.peak_n:5.1f} N  {p.n_fsr} samples {p.message}"
        )
        self._status.update(text)


def fit_table(fits: dict[str, PadFit]) -> Table:
    from rich.table import Table

    t = Table(title="FSR calibration (error in newtons against the reference)")
    for col in ("pad", "model", "R2", "RMSE N", "max err N", "held-out RMSE N"):
        t.add_column(col, justify="right" if col not in ("pad", "model") else "left")
    for pad, fit in fits.items():
        for kind, mf in fit.fits.items():
            q = mf.quality
            chosen = kind == fit.chosen
            t.add_row(
                pad if chosen else "",
                f"{kind} *" if chosen else kind,
                f"{q.r2:.4f}",
                f"{q.rmse_n:.3f}",
                f"{q.max_error_n:.2f}",
                f"{q.heldout_rmse_n:.3f}",
            )
    return t


# ------------------------------------------------------------------------ calibrate-fsr ---


def serial_ports_found() -> list[str]:
    """The serial ports pyserial sees, ``device (description)``, sorted."""
    try:
        from serial.tools.list_ports import comports

        ports = list(comports())
    except (ImportError, OSError):  # pragma: no cover - platform without a port scanner
        return []
    out = []
    for p in sorted(ports, key=lambda p: str(p.device)):
        desc = str(p.description or "")
        out.append(f"{p.device} ({desc})" if desc and desc not in ("n/a", p.device) else p.device)
    return out


def ports_found_text() -> str:
    return ", ".join(serial_ports_found()) or "none found"


def check_port_present(option: str, url: str) -> None:
    """A device path that does not exist: one line naming it and the serial ports there are.

    Exit 5 (SensorAbsentError), as when the rig opens it: graspctl cannot tell an unplugged
    device from a mistyped one, and names every port it can see for either case. A pyserial
    URL (socket://, rfc2217://, loop://) and Windows COM names are left for pyserial to open.
    """
    if "://" in url or os.name == "nt" or Path(url).exists():
        return
    raise SensorAbsentError(
        f"{option}: no serial device at {url} (plugged in?); serial ports found: "
        f"{ports_found_text()}"
    )


def json_safe(value: Any) -> Any:
    """NaN/inf (an R2 of a flat series) become null: json.dumps would write invalid JSON."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    return value


def print_json(document: dict[str, Any]) -> None:
    typer.echo(json.dumps(json_safe(document), indent=1, allow_nan=False))


@guarded
def calibrate_fsr_cmd(
    port: Annotated[
        str | None,
        typer.Option(help="fsr_stream Arduino: a pyserial URL (/dev/ttyUSB0, socket://...)."),
    ] = None,
    gauge: Annotated[
        str | None,
        typer.Option(help="Reference from a Mark-10 style force gauge at this URL, not the HX711."),
    ] = None,
    baud: Annotated[int, typer.Option(help="Arduino baud rate.")] = 1_000_000,
    gauge_baud: Annotated[int, typer.Option(help="Force gauge baud rate.")] = 115_200,
    loadcell_counts_per_n: Annotated[
        float, typer.Option(help="HX711 counts per newton of your load cell (its calibration).")
    ] = 43_781.5,
    max_force: Annotated[
        float,
        typer.Option(help="Press up to this force, N (the paper: 50, also the maximum)."),
    ] = 20.0,
    pads: Annotated[
        str | None,
        typer.Option(help="Pads to calibrate, e.g. ff,mf; default: all five, ff,mf,rf,lf,th."),
    ] = None,
    out: Annotated[Path | None, typer.Option("--out", "--calibration", help=_out_help())] = None,
    seed: Annotated[
        int,
        typer.Option(
            min=0,
            max=MAX_SEED,
            help="Simulated press: the simulated pads' seed (the sim profile's pad_seed).",
        ),
    ] = 0,
    rig_name: Annotated[
        str,
        typer.Option(
            "--rig", help="Rig name: recorded in the file, and the default folder's <rig>."
        ),
    ] = "sim",
    ramp_s: Annotated[
        float, typer.Option(help="Simulated press: seconds for each ramp (up, and down).")
    ] = 4.0,
    model: Annotated[
        ModelOption,
        typer.Option(
            help="The law to write: auto (lowest held-out error), or force one; linear_counts "
            "is the paper's straight line in counts. Every law is still fitted and reported."
        ),
    ] = ModelOption.auto,
    yes: Annotated[bool, typer.Option("--yes", "-y", help="No prompts.")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No live display.")] = False,
    as_json: Annotated[bool, typer.Option("--json", help=_JSON_HELP)] = False,
) -> None:
    from rich.console import Console

    from graspctl.rig.sim.press import MAX_PRESS_FORCE_N

    console = Console(stderr=as_json)
    pad_names = parse_pads(pads)
    if not 0 < max_force <= MAX_PRESS_FORCE_N:
        raise CalibrationError(
            f"--max-force {max_force:g}: use a force in (0, {MAX_PRESS_FORCE_N:g}] N"
        )
    if not 0.2 <= ramp_s <= 120:
        raise CalibrationError(f"--ramp-s {ramp_s:g}: use 0.2 to 120 s")
    for option, rate in (("--baud", baud), ("--gauge-baud", gauge_baud)):
        if rate <= 0:  # pyserial's "Not a valid baudrate" came only once the port opened (exit 5)
            raise CalibrationError(f"{option} {rate}: give a positive baud rate, e.g. 115200")
    if gauge is not None and port is None:
        raise CalibrationError("--gauge needs --port: the simulated press has its own load cell")
    if port is not None:
        check_port_present("--port", port)
    if gauge is not None:
        check_port_present("--gauge", gauge)
    from graspctl.calibration.procedure import PressPlan, calibrate_fsr
    from graspctl.paths import calibration_dir

    out = calibration_dir(rig_name, out)
    check_writable(out)
    plan = PressPlan(max_force_n=max_force)
    partial: dict[str, PadSeries] = {}
    live = LiveLine(console, quiet)

    fsr: FsrPads
    reference: ReferenceForce
    clock: RigClock
    guide: PadGuide
    with contextlib.ExitStack() as stack:
        if port is None:
            if not quiet:
                console.print(
                    f"no --port: the simulated press (serial ports found: {ports_found_text()})"
                )
            from graspctl.rig.sim.backend import SIM_PRESS_REFERENCE, sim_rig_identity
            from graspctl.rig.sim.press import PressProfile, SimPress

            press = SimPress(
                pad_names,
                seed=seed,
                max_force_n=max_force,
                profile=PressProfile(ramp_up_s=ramp_s, ramp_down_s=ramp_s),
            )
            stack.enter_context(press)
            fsr, reference, clock, guide = press, press, press, press
            rig_id = sim_rig_identity(rig_name, seed)
            ref_id = SIM_PRESS_REFERENCE
        else:
            from graspctl.rig.serial import ArduinoFsrRig, HostClock, SerialForceGauge

            host = HostClock()
            arduino = ArduinoFsrRig(
                port, baud=baud, clock=host, loadcell_counts_per_n=loadcell_counts_per_n
            )
            stack.enter_context(arduino)
            fsr, clock = arduino, host
            guide = OperatorGuide(console, yes, prompt_on_stderr=as_json)
            rig_id = f"{rig_name} (arduino {port})"
            if gauge is None:
                reference = arduino
                ref_id = f"HX711 on {port}, {loadcell_counts_per_n:g} counts/N"
            else:
                g = SerialForceGauge(gauge, baud=gauge_baud, clock=host)
                stack.enter_context(g)
                reference = g
                ref_id = f"force gauge at {gauge}"
        try:
            with live.running():
                run = calibrate_fsr(
                    fsr,
                    reference,
                    clock,
                    pad_names=pad_names,
                    guide=guide,
                    plan=plan,
                    on_progress=live,
                    partial=partial,
                )
        except GraspctlError as e:
            kept = save_series(out / "fsr_series.partial.npz", partial)
            where = f"; samples so far kept in {kept}" if kept else ""
            raise type(e)(f"{e}{where}") from None

    run = _apply_model(run, model.value, out)
    document = _report_run(console, run, out, rig_id, ref_id, forced=model != ModelOption.auto)
    if as_json:
        print_json(document)


def _apply_model(run: FsrCalibrationRun, model: str, out: Path) -> FsrCalibrationRun:
    """The run with ``--model`` as every pad's chosen law; the press is kept if one cannot be."""
    import dataclasses

    from graspctl.calibration.fit import force_model

    if model == "auto":
        return run
    try:
        fits = {pad: force_model(fit, model) for pad, fit in run.fits.items()}  # type: ignore[arg-type]
    except CalibrationError as e:
        kept = save_series(out / "fsr_series.npz", run.series)
        where = f"; the press is kept in {kept}" if kept else ""
        raise CalibrationError(f"{e}{where}") from None
    warnings = tuple(w for f in fits.values() for w in f.warnings)
    return dataclasses.replace(run, fits=fits, warnings=warnings)


def _report_run(
    console: Console,
    run: FsrCalibrationRun,
    out: Path,
    rig_id: str,
    ref_id: str,
    *,
    forced: bool = False,
) -> dict[str, Any]:
    """Print the fit, write the file and the series; the --json document of what was done."""
    from graspctl.calibration.store import build_fsr_file, plain_data, write_fsr_calibration

    console.print(fit_table(run.fits))
    for pad, fit in run.fits.items():
        lo, hi = fit.valid_force_n
        clo, chi = fit.valid_counts
        console.print(
            f"{pad}: {fit.chosen}, valid {lo:.2f}-{hi:.1f} N ({clo}-{chi} counts), "
            f"{fit.n_samples} samples"
        )
    for w in run.warnings:
        console.print(f"[yellow]warning: {w}[/yellow]")
    data = build_fsr_file(
        run, rig=rig_id, reference=ref_id, selection="forced" if forced else "auto"
    )
    result = write_fsr_calibration(data, out)
    series = save_series(out / "fsr_series.npz", run.series)
    console.print(f"wrote {result.path}")
    if result.previous is not None:
        console.print(f"previous file kept as {result.previous}")
    for line in result.changes:
        console.print(f"  change: {line}")
    return {
        "kind": "fsr_calibration",
        "file": str(result.path),
        "previous": None if result.previous is None else str(result.previous),
        "series": None if series is None else str(series),
        "rig": rig_id,
        "reference": ref_id,
        "divider_r_ohm": data.divider_r_ohm,
        "adc_steps": data.adc_steps,
        "pads": {pad: plain_data(pc) for pad, pc in data.pads.items()},
        "warnings": list(run.warnings),
        "changes": list(result.changes),
    }


# -------------------------------------------------------------------------------- tare ---


@guarded
def tare_cmd(
    rig_name: Annotated[
        str, typer.Option("--rig", help="Rig profile (a name or a YAML file).")
    ] = "sim",
    seed: Annotated[int, typer.Option(min=0, max=MAX_SEED, help="Simulator seed.")] = 0,
    out: Annotated[Path | None, typer.Option("--out", "--calibration", help=_out_help())] = None,
    samples: Annotated[
        int | None, typer.Option(help="Readings per channel (default: the profile's tare.samples).")
    ] = None,
    absent: Annotated[
        str | None,
        typer.Option(help="Simulator fault injection: fingers whose BioTac reads as absent."),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help=_JSON_HELP)] = False,
) -> None:
    import dataclasses

    import numpy as np
    from rich.console import Console

    from graspctl.calibration.procedure import tare
    from graspctl.calibration.store import build_tare_file, read_previous_tare, write_tare
    from graspctl.paths import calibration_dir
    from graspctl.profiles import load_rig
    from graspctl.rig.factory import RigOptions, build_tactile

    console = Console(stderr=as_json)
    gone = parse_pads(absent, option="--absent") if absent else ()
    profile = load_rig(rig_name)
    params = profile.control.tare
    if samples is not None:
        if not 5 <= samples <= 10_000:
            raise CalibrationError(f"--samples {samples}: use 5 to 10000")
        params = dataclasses.replace(params, samples=samples)
    out = calibration_dir(profile.name, out)
    check_writable(out)
    previous = read_previous_tare(out)
    rig = build_tactile(profile, RigOptions(seed=seed, absent=gone))
    rig.connect()
    try:
        result = tare(rig.tactile, rig.clock, params, previous=previous)
    finally:
        rig.close()
    rig_id = rig.name
    from rich.table import Table

    t = Table(title=f"BioTac tare ({params.samples} readings per channel)")
    for col in ("finger", "PDC mean", "PDC std", "electrodes mean (min-max)", "TDC mean"):
        t.add_column(col)
    for f, b in result.baseline.items():
        t.add_row(
            f,
            f"{b.pdc_mean:.1f}",
            f"{b.pdc_std:.2f}",
            f"{np.min(b.electrodes_mean):.0f}-{np.max(b.electrodes_mean):.0f}",
            f"{b.tdc_mean:.0f}",
        )
    console.print(t)
    for w in result.warnings:
        console.print(f"[yellow]warning: {w}[/yellow]")
    written = write_tare(build_tare_file(result.baseline, rig=rig_id, samples=params.samples), out)
    console.print(f"wrote {written.path}")
    if written.previous is not None:
        console.print(f"previous tare kept as {written.previous}")
    if as_json:
        print_json(
            {
                "kind": "biotac_tare",
                "file": str(written.path),
                "previous": None if written.previous is None else str(written.previous),
                "rig": rig_id,
                "samples": params.samples,
                "fingers": result.baseline.to_dict(),
                "warnings": list(result.warnings),
            }
        )
