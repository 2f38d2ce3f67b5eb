"""The viser dashboard: GUI, 3D scene, traces, wired to the simulation thread.

Data flow (one direction each way):

* GUI callbacks write only to the :class:`dashboard.settings.SettingsStore`
  (validated settings, pause / single-step / reset requests);
* the :class:`dashboard.sim_thread.SimulationThread` reads the store every step and
  appends rows to its history ring;
* a publisher thread reads the ring and draws: the arm at ``frame_rate`` (15 Hz), the
  traces, wrist trails and the desired pose's ghost at ``plot_rate`` (5 Hz), both shared
  among the open tabs (:mod:`dashboard.budget`), the readouts at ``readout_rate``;
* an analysis thread has ``hha_ctrl.analysis.analyze`` (python-control, about 0.2 s)
  run in a worker process (:mod:`dashboard.observer_report`) for the observer settings
  once they have been still for ``analysis_delay`` s.

Every GUI element is a server-wide one, so every open tab shows and steers the same
simulation; a tab that closes leaves nothing behind (no per-client state is kept).
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import dataclasses
import functools
import html
import math
import multiprocessing
import shlex
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import viser

from dashboard.budget import draw_intervals
from dashboard.controls import Note, NumberControl, Range
from dashboard.observer_report import analysis_markdown
from dashboard.page_script import page_script_html
from dashboard.plots import PlotConfig, TracePanel, sampled, window_metrics
from dashboard.scene import ArmScene, Body, WristTrails
from dashboard.settings import (
    DashboardSettings,
    RunState,
    SettingsStore,
    build_controller,
    from_run_settings,
    run_settings,
    settings_file_text,
)
from dashboard.sim_thread import SimulationConfig, SimulationThread
from dashboard.startup import PortBusyError
from hha_ctrl.config import CONTROLLER_NAMES, preset_names
from hha_experiments.results import write_csv
from hha_experiments.settings import parse_settings
from hha_plant import PAPER_INITIAL_POSITION, ArmParams

#: Speed choices of the dropdown: label -> simulated s per wall-clock s.
SPEEDS: dict[str, float] = {
    "0.05x": 0.05, "0.1x": 0.1, "0.25x": 0.25, "0.5x": 0.5, "1x (real time)": 1.0,
    "2x": 2.0, "5x": 5.0, "as fast as it goes": math.inf,
}  # fmt: skip

#: Slider (min, max, step) per settings field; units in the labels.
SLIDER_RANGES: dict[str, tuple[float, float, float]] = {
    "surface_gain": (1.0, 200.0, 1.0),
    "switching_gain": (0.5, 100.0, 0.5),
    "reaching_gain": (0.5, 50.0, 0.5),
    "eso_bandwidth": (10.0, 2500.0, 10.0),
    "disturbance_gain": (0.0, 5.0, 0.1),
    "payload_mass": (0.0, 10.0, 0.1),
    "boundary_layer": (0.0, 0.2, 0.001),
}

#: The panel (its note) of each slider's settings field.
_FOLDER_OF: dict[str, str] = {
    "surface_gain": "controller", "switching_gain": "controller", "reaching_gain": "controller",
    "boundary_layer": "controller", "eso_bandwidth": "eso", "disturbance_gain": "plant",
    "payload_mass": "plant",
}  # fmt: skip


def _shown_vector(settings: DashboardSettings, name: str) -> tuple[float, ...]:
    """What the three sliders of field ``name`` show at start (Lambda: the chosen
    controller's, or the SMC-ESO's while the FSMC-ESO's live values are not in yet)."""
    if name == "switching_gain":
        return settings.switching_gain or settings.eso_switching_gain
    return getattr(settings, name)


class _LateNote(Note):
    """The note ``notes[key]``, looked up when used (a panel's note is made after its
    controls, so that it shows under them)."""

    def __init__(self, notes: dict[str, Note], key: str) -> None:
        self._notes, self._key = notes, key

    def show(self, owner: str, text: str) -> None:
        self._notes[self._key].show(owner, text)

    def clear(self, owner: str | None = None) -> None:
        self._notes[self._key].clear(owner)

    @property
    def text(self) -> str:
        return self._notes[self._key].text


def command_html(command: str) -> str:
    """The equivalent command as HTML: wrapped one option per line (shell line
    continuations, so the copied text runs as it is) with a copy button."""
    words = shlex.split(command)
    lines, line, stem = [words[:2]], [], None
    for option, value in zip(words[2::2], words[3::2], strict=True):
        key = value.split("=", 1)[0].rstrip("0123456789")  # K1, K2, K3 share a line
        if line and key != stem:
            lines.append(line)
            line = []
        line += [option, value]
        stem = key
    lines.append(line)
    text = " \\\n  ".join(shlex.join(words) for words in lines)
    shown = html.escape(text)
    return (
        "<div style='font-size:0.8em'>Same run from the command line:</div>"
        "<pre class='hha-command' style='white-space:pre-wrap;overflow-wrap:anywhere;"
        "font-size:0.75em;margin:0.3em 0;padding:0.4em;background:rgba(128,128,128,0.12);"
        f"border-radius:4px'>{shown}</pre>"
        "<button type='button' class='hha-copy' style='font-size:0.8em;padding:0.2em 0.8em' "
        "onclick=\"const t=this.previousElementSibling.textContent;const b=this;"
        "const done=()=>{b.textContent='Copied';setTimeout(()=>b.textContent='Copy command',1500)};"
        "if(navigator.clipboard&&window.isSecureContext){navigator.clipboard.writeText(t)"
        ".then(done)}else{const a=document.createElement('textarea');a.value=t;"
        "document.body.appendChild(a);a.select();document.execCommand('copy');a.remove();done()}"
        "\">Copy command</button>"
    )


#: The Pareto dropdown's entry that loads nothing.
PARETO_NONE = "(choose a settings file)"

#: File name of the settings download.
SETTINGS_FILE = "hha_settings.toml"


@dataclass(frozen=True)
class DashboardConfig:
    """Where the dashboard listens and how often it redraws."""

    host: str = "127.0.0.1"
    """Interface to listen on."""
    port: int = 8080
    """TCP port (0: any free one). A taken port is refused (PortBusyError), not replaced
    by the next free one as viser would."""
    simulation: SimulationConfig = field(default_factory=SimulationConfig)
    """Step, history length and pacing of the background co-simulation."""
    plots: PlotConfig = field(default_factory=PlotConfig)
    """Rolling window and sampling of the traces."""
    frame_rate: float = 15.0
    """3D pose updates per wall-clock s, shared among the open tabs (each of N tabs gets
    frame_rate / N: :mod:`dashboard.budget`). Every update makes each tab render 3D frames
    for a while: the drawing budget, see the README's frame rates."""
    plot_rate: float = 5.0
    """Trace, trail and desired-pose (ghost) updates per wall-clock s, shared among the
    open tabs as ``frame_rate`` is."""
    readout_rate: float = 2.0
    """Status and metrics updates per wall-clock s."""
    analysis_delay: float = 0.4
    """The observer analysis runs once its inputs have been still this long, s."""
    trail_length: float = 2.0
    """Length of the hand's actual / desired trails, simulated s."""
    initial: DashboardSettings = field(default_factory=DashboardSettings)
    """Settings at start (the library's defaults)."""
    worker_grace: float = 1.0
    """On stop, s the analysis worker may take to finish before it is terminated."""
    pareto_dir: Path | None = None
    """A folder of settings files (``hha tune``'s ``pareto/``), offered in a dropdown
    that loads the chosen one as "Load settings" does; None: no dropdown."""
    pixel_ratio: float | None = None
    """Canvas pixels per CSS pixel of the 3D view, 1 (a frame's cost grows with its pixel
    count: 0.5 draws a quarter of them, for browsers without a GPU); None: viser's own
    (the screen's, lowered to 3/4 of it while frames are slow). Carried by :attr:`url`
    (viser's ``fixedDpr`` query parameter): a page opened without it uses viser's."""
    software_pixel_ratio: float | None = 0.5
    """The pixel ratio a page switches itself to when its browser draws WebGL in software
    (no GPU) and its address sets none (:mod:`dashboard.page_script`), canvas pixels per
    CSS pixel in [0.1, 4]; None: it keeps viser's. Measured: two tabs at 8 frames/s at the
    screen's ratio, 15 at 0.5, on a 2-core machine without a GPU."""

    def __post_init__(self) -> None:
        if not (isinstance(self.port, int) and 0 <= self.port <= 65535):
            raise ValueError(
                f"DashboardConfig.port must be an integer in [0, 65535], got {self.port!r}"
            )
        for name in ("frame_rate", "plot_rate", "readout_rate", "analysis_delay", "trail_length",
                     "worker_grace"):  # fmt: skip
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ValueError(f"DashboardConfig.{name} must be a finite number > 0, got {v!r}")
        for name in ("pixel_ratio", "software_pixel_ratio"):
            ratio = getattr(self, name)
            if ratio is not None and not (
                isinstance(ratio, int | float) and math.isfinite(ratio) and 0.1 <= ratio <= 4
            ):
                raise ValueError(
                    f"DashboardConfig.{name} must be None or a number in [0.1, 4], got {ratio!r}"
                )

    def address(self, port: int) -> str:
        """The page's address for a server on ``port`` (with the pixel ratio, if set)."""
        host = self.host if self.host not in ("0.0.0.0", "") else "127.0.0.1"
        ratio = "" if self.pixel_ratio is None else f"/?fixedDpr={self.pixel_ratio:g}"
        return f"http://{host}:{port}{ratio}"


def run_csv(rows: np.ndarray, controller: str, step: float) -> bytes:
    """The kept history as CSV bytes, written by ``hha_experiments.results.write_csv``
    (the format of ``hha simulate --out``); ``controller`` and ``step`` (s) are not in
    the file (kept for the caller's file name)."""
    with tempfile.TemporaryDirectory() as tmp:
        return write_csv(rows, Path(tmp) / "run.csv").read_bytes()


def _stop_pool(pool: concurrent.futures.ProcessPoolExecutor, grace: float) -> None:
    """Shut the worker pool down; a worker still busy after ``grace`` s (e.g. still
    importing python-control when a SIGTERM arrives) is terminated, so none outlives us."""
    workers = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    deadline = time.monotonic() + grace
    for worker in workers:
        worker.join(max(0.0, deadline - time.monotonic()))
    for worker in workers:
        if worker.is_alive():
            worker.terminate()
            worker.join(1.0)
    pool.shutdown(wait=True)


class Dashboard:
    """The viser server with its GUI, the simulation thread and the drawing threads."""

    def __init__(self, config: DashboardConfig | None = None) -> None:
        """config: address, rates and initial settings (defaults: the paper's scenario)."""
        self.config = cfg = config or DashboardConfig()
        self.store = SettingsStore(cfg.initial)
        self.sim = SimulationThread(self.store, cfg.simulation)
        self.params = ArmParams()
        self.server = viser.ViserServer(host=cfg.host, port=cfg.port, label="HHA co-simulation")
        if cfg.port != 0 and self.server.get_port() != cfg.port:
            moved = self.server.get_port()
            self.server.stop()
            raise PortBusyError(
                f"port {cfg.port} on {cfg.host} is in use (the next free one would be {moved}); "
                "stop what listens there or choose another port"
            )
        self._stop = threading.Event()
        self._lambda_lock = threading.RLock()
        self._last_payload = math.nan
        self._analysis_pool: concurrent.futures.ProcessPoolExecutor | None = None
        self._build_scene()
        self._build_gui()
        self._threads = [
            threading.Thread(target=self._publish_loop, name="hha-publisher", daemon=True),
            threading.Thread(target=self._analysis_loop, name="hha-analysis", daemon=True),
        ]

    # -- lifecycle ---------------------------------------------------------------------
    @property
    def port(self) -> int:
        """The TCP port the server listens on."""
        return self.server.get_port()

    @property
    def url(self) -> str:
        """Address to open in a browser (with the pixel ratio, if one is set)."""
        return self.config.address(self.port)

    def start(self) -> Dashboard:
        """Start the simulation and drawing threads; returns self."""
        self._analysis_pool = concurrent.futures.ProcessPoolExecutor(
            max_workers=1, mp_context=multiprocessing.get_context("spawn")
        )
        self.sim.start()
        for t in self._threads:
            t.start()
        return self

    def stop(self) -> None:
        """Stop every thread and the server."""
        self._stop.set()
        self.sim.stop()
        for t in self._threads:
            if t.is_alive():
                t.join(5.0)
        if self._analysis_pool is not None:
            _stop_pool(self._analysis_pool, self.config.worker_grace)
        self.server.stop()

    def __enter__(self) -> Dashboard:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # -- scene ---------------------------------------------------------------------------
    def _build_scene(self) -> None:
        scene = self.server.scene
        scene.set_up_direction("+z")
        # Plain lights, no environment map and no shadows: an order of magnitude cheaper
        # to render (measured 4 -> 25 frames/s in software WebGL), same readability.
        scene.configure_environment_map(None)
        scene.configure_default_lights(enabled=False, cast_shadow=False)
        scene.add_light_ambient("/light/ambient", intensity=1.6)
        scene.add_light_directional(
            "/light/key", intensity=2.2, position=(0.2, -1.0, 1.2), cast_shadow=False
        )
        scene.add_light_directional("/light/fill", intensity=0.8, position=(0.6, 1.0, 0.5))
        self.body = Body(self.server)
        g = self.body.geometry
        floor = g.torso_centre[2] - g.torso_size[2] / 2  # the grid at the torso's waist
        self.grid = scene.add_grid(
            "/ground", width=1.2, height=1.0, position=(0.3, 0.1, floor),
            cell_size=0.05, section_size=0.25, plane="xy", shadow_opacity=0.0,
        )  # fmt: skip
        q0 = PAPER_INITIAL_POSITION
        self.ghost = ArmScene(self.server, self.params, q0, prefix="/desired", ghost=True)
        self.arm = ArmScene(self.server, self.params, q0, prefix="/arm")
        self.trails = WristTrails(self.server, self.params)
        cam = self.server.initial_camera
        cam.look_at = (0.22, 0.05, 0.12)
        cam.position = (0.55, -1.15, 0.55)
        cam.up = (0.0, 0.0, 1.0)
        cam.fov = 50.0 * math.pi / 180.0

    # -- GUI -----------------------------------------------------------------------------
    def _fmu_text(self) -> str:
        """Which plant FMU the co-simulation runs (``fmu.select.describe_fmu``)."""
        from fmu.select import describe_fmu

        path = self.config.simulation.fmu_path
        if path is None:
            return "Plant FMU: none"
        with contextlib.suppress(ValueError):  # shown relative to the working folder
            path = Path(path).resolve().relative_to(Path.cwd())
        return f"Plant FMU: `{describe_fmu(path)}`"

    def _build_gui(self) -> None:
        gui = self.server.gui
        gui.configure_theme(
            control_width="medium", show_share_button=False, brand_color=(31, 119, 180),
            titlebar_content=None,
        )  # fmt: skip
        gui.main_panel.dock_left()
        _, settings = self.store.snapshot()
        self.status_md = gui.add_markdown("**starting**")
        self.page_script = gui.add_html(page_script_html(self.config.software_pixel_ratio))
        self.fmu_md = gui.add_markdown(self._fmu_text())
        self.run_buttons = gui.add_button_group("Run", ("Pause", "Resume", "Reset"))
        self.run_buttons.on_click(self._on_run_button)
        self.step_buttons = gui.add_button_group("Single-step", ("+1 step", "+10", "+100"))
        self.step_buttons.on_click(self._on_step_button)
        speeds = dict(SPEEDS)
        label = next((k for k, v in speeds.items() if v == settings.speed), None)
        if label is None:  # an initial speed that is not one of the choices
            label = f"{settings.speed:g}x"
            speeds[label] = settings.speed
        self.speed = gui.add_dropdown("Speed", tuple(speeds), initial_value=label)
        self.speed.on_update(lambda _: self._write(speed=speeds[self.speed.value]))
        self.refused_md = gui.add_markdown("")
        self.sliders: dict[str, list[viser.GuiSliderHandle[float]]] = {}
        self.numbers: dict[str, list[NumberControl]] = {}
        self.notes: dict[str, Note] = {}
        self._build_controller_gui(settings)
        with gui.add_folder("ESO"):
            self.eso_md = gui.add_markdown("")
            self._add_joint_sliders("eso_bandwidth", "w0_{} (rad/s)", settings)
            self.notes["eso"] = Note(self.server)
            self.analysis_md = gui.add_markdown("analysis pending")
        with gui.add_folder("Plant"):
            self._add_scalar_slider("disturbance_gain", "disturbance gain (1)", settings)
            self._add_scalar_slider("payload_mass", "payload (kg)", settings)
            self.notes["plant"] = Note(self.server)
        with gui.add_folder("Readouts (last 3 s)"):
            self.metrics_md = gui.add_markdown("waiting for data")
        self.export_button = gui.add_button("Export run to CSV")
        self.export_button.on_click(self._on_export)
        self._build_settings_file_gui()
        self._sync_switching_sliders(settings)
        self._sync_command(settings)

        self.plot_panel = gui.add_panel()
        with self.plot_panel.add_tab("Traces"):
            self.plots = TracePanel(self.server, self.config.plots, self.config.simulation.step)
        self.plot_panel.dock_right()
        self.plot_panel.set_width(430)

    def _build_controller_gui(self, settings: DashboardSettings) -> None:
        gui = self.server.gui
        with gui.add_folder("Controller"):
            self.controller = gui.add_dropdown(
                "Controller", CONTROLLER_NAMES, initial_value=settings.controller
            )
            self.controller.on_update(self._on_controller)
            self._add_joint_sliders("surface_gain", "K{} (1/s)", settings)
            self._add_joint_sliders("switching_gain", "Lambda{} (m/s^2)", settings)
            self._add_joint_sliders("reaching_gain", "k{} (1/s)", settings)
            self._add_scalar_slider("boundary_layer", "boundary layer phi (m/s)", settings)
            self.notes["controller"] = Note(self.server)
            self.reading = gui.add_dropdown(
                "Fuzzy reading", preset_names(), initial_value=settings.reading,
                hint="Fig. 5(c)'s output sets (FSMC-ESO): see hha_ctrl/README.md",
            )  # fmt: skip
            self.reading.on_update(lambda _: self._write(reading=self.reading.value))
            self.reading_md = gui.add_markdown("")
            self.paper_button = gui.add_button("Paper gains")
            self.paper_button.on_click(lambda _: self._paper_gains())

    def _build_settings_file_gui(self) -> None:
        gui = self.server.gui
        with gui.add_folder("Settings file"):
            self.save_button = gui.add_button("Save settings")
            self.save_button.on_click(self._on_save_settings)
            self.load_button = gui.add_upload_button(
                "Load settings", mime_type=".toml",
                hint="a settings file (TOML); the run restarts from it",
            )  # fmt: skip
            self.load_button.on_upload(self._on_load_settings)
            if self.config.pareto_dir is not None:
                self._add_pareto_dropdown(self.config.pareto_dir)
            self.load_md = gui.add_markdown("")
            self.command_html = gui.add_html("")

    def _add_scalar_slider(self, name: str, label: str, settings: DashboardSettings) -> None:
        note = _FOLDER_OF[name]
        control = NumberControl(
            self.server, label, Range(*SLIDER_RANGES[name]), float(getattr(settings, name)),
            self._note(note), functools.partial(self._write_field, name),
        )  # fmt: skip
        self.numbers[name] = [control]
        self.sliders[name] = [control.handle]

    def _add_joint_sliders(self, name: str, label: str, settings: DashboardSettings) -> None:
        values = _shown_vector(settings, name)
        controls = []
        for j in range(3):
            write = functools.partial(self._write_joint, name, j)
            controls.append(NumberControl(
                self.server, label.format(j + 1), Range(*SLIDER_RANGES[name]), float(values[j]),
                self._note(_FOLDER_OF[name]), write,
            ))  # fmt: skip
        self.numbers[name] = controls
        self.sliders[name] = [c.handle for c in controls]

    def _note(self, folder: str) -> Note:
        """The note of ``folder`` (made when its controls are complete; until then the
        controls get a proxy that finds it)."""
        return _LateNote(self.notes, folder)

    # -- GUI callbacks (write the store only) ---------------------------------------------
    def _write(self, **changes: object) -> None:
        try:
            self.store.update(**changes)
        except ValueError as exc:
            self.refused_md.content = f"**Not accepted:** {exc}"

    def _propose(self, **changes: object) -> str:
        """Store ``changes`` if the settings and the library accept them; "" or the reason."""
        _, current = self.store.snapshot()
        try:
            new = dataclasses.replace(current, **changes)
        except ValueError as exc:
            return str(exc)
        if new.control_fields() != current.control_fields():
            _, reason = build_controller(new, self.config.simulation.step)
            if reason:
                return reason
        self.store.update(**changes)
        return ""

    def _write_field(self, name: str, value: float) -> str:
        return self._propose(**{name: float(value)})

    def _write_joint(self, name: str, joint: int, value: float) -> str:
        _, s = self.store.snapshot()
        if name == "eso_bandwidth" and s.controller == "smc":
            return "the SMC has no observer (the ESO panel is off)"
        if name == "switching_gain":
            if s.controller == "fsmc-eso":
                return "the FSMC-ESO schedules its switching gain itself (shown, read-only)"
            name = "smc_switching_gain" if s.controller == "smc" else "eso_switching_gain"
        vector = list(getattr(s, name))
        vector[joint] = float(value)
        return self._propose(**{name: tuple(vector)})

    def _on_controller(self, _event: object) -> None:
        with self._lambda_lock:
            settings = self.store.update(controller=self.controller.value)
            self._sync_switching_sliders(settings)

    def _sync_switching_sliders(self, settings: DashboardSettings) -> None:
        lam = settings.switching_gain
        for j, control in enumerate(self.numbers["switching_gain"]):
            control.handle.disabled = lam is None
            control.handle.hint = (
                "FSMC-ESO: the live fuzzy lambda (read-only)" if lam is None
                else f"fixed switching gain of the {settings.controller}"
            )  # fmt: skip
            if lam is not None:
                control.show(float(lam[j]))
        self._sync_applicability(settings)

    def _sync_applicability(self, settings: DashboardSettings) -> None:
        """Controls that do not apply to the chosen controller are off, and say why."""
        fuzzy = settings.controller == "fsmc-eso"
        self.reading.disabled = not fuzzy
        self.reading_md.content = (
            "" if fuzzy else f"*Fuzzy reading: FSMC-ESO only; off for the {settings.controller}.*"
        )
        no_eso = settings.controller == "smc"
        for handle in self.sliders["eso_bandwidth"]:
            handle.disabled = no_eso
        self.eso_md.content = (
            "*Off: the SMC has no observer. These bandwidths apply to SMC-ESO and FSMC-ESO.*"
            if no_eso else ""
        )  # fmt: skip
        self.analysis_md.visible = not no_eso

    def show_live_lambda(self) -> tuple[float, ...] | None:
        """While FSMC-ESO runs: the Lambda controls show its latest fuzzy lambda per joint
        (read-only), m/s^2; returns the values shown, or None (fixed gains shown)."""
        with self._lambda_lock:
            _, settings = self.store.snapshot()
            row = self.sim.history.latest()
            if settings.controller != "fsmc-eso" or row is None:
                return None
            if self.store.status().controller != "fsmc-eso":
                return None
            values = tuple(float(row[f"lambda{j}"]) for j in (1, 2, 3))
            for control, value in zip(self.numbers["switching_gain"], values, strict=True):
                control.show(round(value, 3))
            return values

    def _paper_gains(self) -> None:
        base = DashboardSettings()
        settings = self.store.update(
            surface_gain=base.surface_gain, smc_switching_gain=base.smc_switching_gain,
            eso_switching_gain=base.eso_switching_gain, reaching_gain=base.reaching_gain,
            eso_bandwidth=base.eso_bandwidth,
        )  # fmt: skip
        for name in ("surface_gain", "reaching_gain", "eso_bandwidth"):
            for j, control in enumerate(self.numbers[name]):
                control.show(float(getattr(settings, name)[j]))
        self._sync_switching_sliders(settings)

    def _on_run_button(self, event: viser.GuiEvent) -> None:
        choice = self.run_buttons.value
        if choice == "Pause":
            self.store.set_paused(True)
        elif choice == "Resume":
            self.store.set_paused(False)
        elif choice == "Reset":
            self.store.request_reset()

    def _on_step_button(self, _event: object) -> None:
        count = {"+1 step": 1, "+10": 10, "+100": 100}[self.step_buttons.value]
        self.store.set_paused(True)
        self.store.request_steps(count)

    def _on_export(self, event: viser.GuiEvent) -> None:
        if event.client is None:
            return
        rows = self.sim.history.last()
        status = self.store.status()
        data = run_csv(rows, status.controller, self.config.simulation.step)
        event.client.send_file_download(
            f"hha_{status.controller or 'run'}.csv", data, save_immediately=True
        )

    def settings_text(self) -> str:
        """The current settings as a settings file (TOML, ``hha simulate --settings``)."""
        _, settings = self.store.snapshot()
        return settings_file_text(settings, self.config.simulation.step)

    def _on_save_settings(self, event: viser.GuiEvent) -> None:
        if event.client is None:
            return
        event.client.send_file_download(
            SETTINGS_FILE, self.settings_text().encode(), save_immediately=True
        )

    def _add_pareto_dropdown(self, folder: Path) -> None:
        """The dropdown of the settings files in ``folder`` (read when chosen)."""
        names = sorted(p.name for p in folder.glob("*.toml"))
        self.pareto = self.server.gui.add_dropdown(
            "Pareto point", (PARETO_NONE, *names), initial_value=PARETO_NONE,
            hint=f"settings files in {folder} (hha tune's Pareto set); the run restarts "
            "from the chosen one",
        )  # fmt: skip
        self.pareto.on_update(lambda _: self._on_pareto(folder / self.pareto.value))

    def _on_pareto(self, path: Path) -> None:
        if path.name == PARETO_NONE:
            return
        try:
            self.load_settings(path.read_text(encoding="utf-8"), path.name)
        except (ValueError, OSError, UnicodeDecodeError) as exc:
            self.load_md.content = f"**Not loaded:** {exc}"
        else:
            self.load_md.content = f"Loaded {path.name}; the run restarted from it."

    def _on_load_settings(self, _event: object) -> None:
        upload = self.load_button.value
        try:
            self.load_settings(upload.content.decode("utf-8"), upload.name)
        except (ValueError, UnicodeDecodeError) as exc:
            self.load_md.content = f"**Not loaded:** {exc}"
        else:
            note = f" {self.load_note}" if self.load_note else ""
            self.load_md.content = f"Loaded {upload.name}; the run restarted from it.{note}"

    def load_settings(self, text: str, source: str = "settings") -> DashboardSettings:
        """Apply a settings file's text and restart the run from it (ParameterError if
        the file is refused; nothing changes then)."""
        run = parse_settings(text, source)  # keys for another controller: left out
        self.load_note = run.left_out_note(source)
        if run.step != self.config.simulation.step:
            raise ValueError(
                f"{source}: step = {run.step:g} s, but this dashboard runs at "
                f"{self.config.simulation.step:g} s (hha dashboard has a fixed step)"
            )
        settings = self.store.update(**from_run_settings(run))
        self._sync_controls(settings)
        self.store.request_reset()
        return settings

    def _sync_controls(self, settings: DashboardSettings) -> None:
        """Every control shows ``settings`` (after a load)."""
        self.controller.value = settings.controller
        self.reading.value = settings.reading
        for name in ("surface_gain", "reaching_gain", "eso_bandwidth"):
            for j, control in enumerate(self.numbers[name]):
                control.show(float(getattr(settings, name)[j]))
        for name in ("boundary_layer", "disturbance_gain", "payload_mass"):
            self.numbers[name][0].show(float(getattr(settings, name)))
        self._sync_switching_sliders(settings)

    def _sync_command(self, settings: DashboardSettings) -> None:
        try:
            run = run_settings(settings, step=self.config.simulation.step)
        except ValueError as exc:
            text = f"<p>(no equivalent command: {html.escape(str(exc))})</p>"
        else:
            text = command_html(run.command_line())
        if self.command_html.content != text:
            self.command_html.content = text

    # -- drawing -------------------------------------------------------------------------
    def _publish_loop(self) -> None:
        cfg = self.config
        next_plot = next_readout = 0.0
        last_time = math.nan
        while not self._stop.is_set():
            start = time.monotonic()
            # the budget is for all tabs together (dashboard.budget)
            every = draw_intervals(cfg.frame_rate, cfg.plot_rate, len(self.server.get_clients()))
            try:
                row = self.sim.history.latest()
                if row is not None and row["time"] != last_time:
                    last_time = float(row["time"])
                    self._draw_arm(row)
                if start >= next_plot:
                    next_plot = start + every.traces
                    self._draw_traces(row)
                if start >= next_readout:
                    next_readout = start + 1.0 / cfg.readout_rate
                    self._update_readouts()
            except Exception as exc:  # drawing must never stop; show what went wrong
                self.refused_md.content = f"**Drawing error:** {type(exc).__name__}: {exc}"
            self._stop.wait(max(0.0, every.pose - (time.monotonic() - start)))

    def _draw_arm(self, row: np.void) -> None:
        """The measured pose (at ``frame_rate``), and the payload sphere if it changed."""
        payload = self.store.status().plant
        m = payload.payload_mass if payload is not None else None
        with self.server.atomic():
            self.arm.update(
                (row["q1"], row["q2"], row["q3"]),
                m if m is not None and m != self._last_payload else None,
            )
        self._last_payload = m if m is not None else self._last_payload

    def _draw_traces(self, row: np.void | None) -> None:
        """The charts, the hand's trails and the desired pose's ghost (at ``plot_rate``:
        the ghost moves slowly, and each pose update costs every tab a 3D frame)."""
        cfg = self.config
        h = cfg.simulation.step
        rows = self.sim.history.last(round(cfg.plots.window / h))
        if len(rows) < 2 or row is None:
            return
        trail = rows[rows["time"] >= rows["time"][-1] - cfg.trail_length]
        # on a fixed grid of steps (not from the slice's start), so that consecutive
        # updates share their poses (WristTrails keeps them)
        trail = sampled(trail, max(1, round(0.02 / h)), h)
        q = np.column_stack([trail[f"q{i}"] for i in (1, 2, 3)])
        qd = np.column_stack([trail[f"qd{i}"] for i in (1, 2, 3)])
        with self.server.atomic():
            self.plots.update(rows)
            self.trails.update(q, qd)
            self.ghost.update((row["qd1"], row["qd2"], row["qd3"]))

    def _update_readouts(self) -> None:
        _, settings = self.store.snapshot()
        self._sync_command(settings)
        self.show_live_lambda()
        status = self.store.status()
        rtf = status.real_time_factor
        rtf_text = f"{rtf:.2f}" if math.isfinite(rtf) else "-"
        state = status.state.value
        text = (
            f"**{state}** | t = {status.time:.3f} s | real-time factor {rtf_text} | "
            f"controller **{status.controller or '-'}** | run {status.run_id}"
        )
        if status.state is RunState.STOPPED and status.message:
            text += (
                f"\n\n**Run stopped:** {status.message}\n\n"
                "Change the setting, then press Reset."
            )
        if self.status_md.content != text:
            self.status_md.content = text
        refused = ""
        if status.refused:
            refused = f"**Not applied (the run goes on with the previous gains):** {status.refused}"
        if self.refused_md.content != refused and not self.refused_md.content.startswith(
            "**Drawing error"
        ):
            self.refused_md.content = refused
        if status.controller:
            rows = self.sim.history.last(round(3.0 / self.config.simulation.step) + 1)
            metrics = window_metrics(rows, status.controller)
            if metrics is not None:
                lines = [
                    "| joint | RMS e (mm) | chattering (N/s) | peak tau (N) |", "|---|---|---|---|",
                ] + [
                    f"| {m.joint} | {m.rms_error * 1e3:.3f} | {m.chattering:.4g} | "
                    f"{m.peak_thrust:.1f} |"
                    for m in metrics
                ]  # fmt: skip
                self.metrics_md.content = "\n".join(lines)

    def _analysis_loop(self) -> None:
        analysed: object = None
        while not self._stop.is_set():
            self._stop.wait(0.1)
            _, settings = self.store.snapshot()
            key = (settings.controller, settings.surface_gain, settings.reaching_gain,
                   settings.eso_bandwidth)  # fmt: skip
            quiet = time.monotonic() - self.store.last_change() >= self.config.analysis_delay
            if key == analysed or not quiet:
                continue
            analysed = key
            assert self._analysis_pool is not None
            try:
                future = self._analysis_pool.submit(
                    analysis_markdown, settings, self.config.simulation.step
                )
                while not self._stop.is_set():
                    try:
                        text = future.result(timeout=0.2)
                        break
                    except concurrent.futures.TimeoutError:
                        continue
                else:
                    return
            except Exception as exc:  # an analysis failure is shown, not fatal
                text = f"**Analysis failed:** {type(exc).__name__}: {exc}"
            self.analysis_md.content = text
