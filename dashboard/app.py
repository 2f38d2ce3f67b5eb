"""The viser dashboard: GUI, 3D scene, traces, wired to the simulation thread.

Data flow (one direction each way):

* GUI callbacks write only to the :class:`dashboard.settings.SettingsStore`
  (validated settings, pause / single-step / reset requests);
* the :class:`dashboard.sim_thread.SimulationThread` reads the store every step and
  appends rows to its history ring;
* a publisher thread reads the ring and draws: the arm at ``frame_rate`` (30 Hz), the
  traces and wrist trails at ``plot_rate`` (10 Hz), the readouts at ``readout_rate``;
* an analysis thread has ``hha_ctrl.analysis.analyze`` (python-control, about 0.2 s)
  run in a worker process (:mod:`dashboard.observer_report`) for the observer settings
  once they have been still for ``analysis_delay`` s.

Every GUI element is a server-wide one, so every open tab shows and steers the same
simulation; a tab that closes leaves nothing behind (no per-client state is kept).
"""

from __future__ import annotations

import concurrent.futures
import math
import multiprocessing
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import viser

from dashboard.observer_report import analysis_markdown
from dashboard.plots import PlotConfig, TracePanel, sampled, window_metrics
from dashboard.scene import ArmScene, WristTrails
from dashboard.settings import (
    DashboardSettings,
    RunState,
    SettingsStore,
    from_run_settings,
    run_settings,
    settings_file_text,
)
from dashboard.sim_thread import SimulationConfig, SimulationThread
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
    "observer_bandwidth": (10.0, 2500.0, 10.0),
    "disturbance_gain": (0.0, 5.0, 0.1),
    "payload_mass": (0.0, 10.0, 0.1),
    "boundary_layer": (0.0, 0.2, 0.001),
}

#: File name of the settings download.
SETTINGS_FILE = "hha_settings.toml"


@dataclass(frozen=True)
class DashboardConfig:
    """Where the dashboard listens and how often it redraws."""

    host: str = "127.0.0.1"
    """Interface to listen on."""
    port: int = 8080
    """TCP port (viser picks the next free one if it is taken)."""
    simulation: SimulationConfig = field(default_factory=SimulationConfig)
    """Step, history length and pacing of the background co-simulation."""
    plots: PlotConfig = field(default_factory=PlotConfig)
    """Rolling window and sampling of the traces."""
    frame_rate: float = 30.0
    """3D pose updates per wall-clock s."""
    plot_rate: float = 10.0
    """Trace and trail updates per wall-clock s."""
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
        self._stop = threading.Event()
        self._lambda_lock = threading.RLock()
        self._showing_live_lambda = False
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
        """Address to open in a browser."""
        host = self.config.host if self.config.host not in ("0.0.0.0", "") else "127.0.0.1"
        return f"http://{host}:{self.port}"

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
        scene.add_grid(
            "/ground", width=1.2, height=1.0, position=(0.3, 0.0, -0.08),
            cell_size=0.05, section_size=0.25, plane="xy", shadow_opacity=0.0,
        )  # fmt: skip
        q0 = PAPER_INITIAL_POSITION
        self.ghost = ArmScene(self.server, self.params, q0, prefix="/desired", ghost=True)
        self.arm = ArmScene(self.server, self.params, q0, prefix="/arm")
        self.trails = WristTrails(self.server, self.params)
        cam = self.server.initial_camera
        cam.look_at = (0.33, 0.0, 0.25)
        cam.position = (0.2, -0.95, 0.48)
        cam.up = (0.0, 0.0, 1.0)
        cam.fov = 50.0 * math.pi / 180.0

    # -- GUI -----------------------------------------------------------------------------
    def _fmu_text(self) -> str:
        """Which plant FMU the co-simulation runs (``fmu.select.describe_fmu``)."""
        from fmu.select import describe_fmu

        path = self.config.simulation.fmu_path
        return "Plant FMU: none" if path is None else f"Plant FMU: `{describe_fmu(path)}`"

    def _build_gui(self) -> None:
        gui = self.server.gui
        gui.configure_theme(
            control_width="medium", show_share_button=False, brand_color=(31, 119, 180),
            titlebar_content=None,
        )  # fmt: skip
        gui.main_panel.dock_left()
        _, settings = self.store.snapshot()
        self.status_md = gui.add_markdown("**starting**")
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

        with gui.add_folder("Controller"):
            self.controller = gui.add_dropdown(
                "Controller", CONTROLLER_NAMES, initial_value=settings.controller
            )
            self.controller.on_update(self._on_controller)
            self.sliders: dict[str, list[viser.GuiSliderHandle[float]]] = {}
            self._add_joint_sliders("surface_gain", "K{} (1/s)", settings.surface_gain)
            lam = settings.switching_gain or settings.eso_switching_gain
            self._add_joint_sliders("switching_gain", "Lambda{} (m/s^2)", lam)
            self._add_joint_sliders("reaching_gain", "k{} (1/s)", settings.reaching_gain)
            self._add_law_controls(settings)
            self.paper_button = gui.add_button("Paper gains")
            self.paper_button.on_click(lambda _: self._paper_gains())
        with gui.add_folder("ESO"):
            self._add_joint_sliders(
                "observer_bandwidth", "w0_{} (rad/s)", settings.observer_bandwidth
            )
            self.analysis_md = gui.add_markdown("analysis pending")
        with gui.add_folder("Plant"):
            self._add_scalar_slider("disturbance_gain", "disturbance gain (1)", settings)
            self._add_scalar_slider("payload_mass", "payload (kg)", settings)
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

    def _add_law_controls(self, settings: DashboardSettings) -> None:
        self._add_scalar_slider("boundary_layer", "boundary layer phi (m/s)", settings)
        self.reading = self.server.gui.add_dropdown(
            "Fuzzy reading", preset_names(), initial_value=settings.reading,
            hint="Fig. 5(c)'s output sets (FSMC-ESO): see hha_ctrl/README.md",
        )  # fmt: skip
        self.reading.on_update(lambda _: self._write(reading=self.reading.value))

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
            self.load_md = gui.add_markdown("")
            self.command_md = gui.add_markdown("")

    def _add_scalar_slider(self, name: str, label: str, settings: DashboardSettings) -> None:
        lo, hi, st = SLIDER_RANGES[name]
        slider = self.server.gui.add_slider(label, lo, hi, st, float(getattr(settings, name)))
        slider.on_update(lambda ev, n=name: self._write(**{n: float(ev.target.value)}))
        self.sliders[name] = [slider]

    def _add_joint_sliders(self, name: str, label: str, values: tuple[float, ...]) -> None:
        lo, hi, st = SLIDER_RANGES[name]
        handles = []
        for j in range(3):
            slider = self.server.gui.add_slider(label.format(j + 1), lo, hi, st, float(values[j]))
            slider.on_update(lambda ev, n=name, j=j: self._write_joint(n, j, ev.target.value))
            handles.append(slider)
        self.sliders[name] = handles

    # -- GUI callbacks (write the store only) ---------------------------------------------
    def _write(self, **changes: object) -> None:
        try:
            self.store.update(**changes)
        except ValueError as exc:
            self.refused_md.content = f"**Not accepted:** {exc}"

    def _write_joint(self, name: str, joint: int, value: float) -> None:
        if name == "switching_gain" and self._showing_live_lambda:
            return  # the display of the live fuzzy lambda, not a user's change
        if name == "switching_gain":
            _, s = self.store.snapshot()
            if s.controller == "fsmc-eso":
                return
            name = "smc_switching_gain" if s.controller == "smc" else "eso_switching_gain"
        try:
            self.store.set_joint(name, joint, float(value))
        except ValueError as exc:
            self.refused_md.content = f"**Not accepted:** {exc}"

    def _on_controller(self, _event: object) -> None:
        with self._lambda_lock:
            settings = self.store.update(controller=self.controller.value)
            self._sync_switching_sliders(settings)

    def _sync_switching_sliders(self, settings: DashboardSettings) -> None:
        lam = settings.switching_gain
        for j, slider in enumerate(self.sliders["switching_gain"]):
            slider.disabled = lam is None
            slider.hint = (
                "FSMC-ESO: the live fuzzy lambda (read-only)" if lam is None
                else f"fixed switching gain of the {settings.controller}"
            )  # fmt: skip
            if lam is not None:
                slider.value = float(lam[j])
        self.reading.disabled = settings.controller != "fsmc-eso"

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
            self._showing_live_lambda = True
            try:
                for slider, value in zip(self.sliders["switching_gain"], values, strict=True):
                    slider.value = round(value, 3)
            finally:
                self._showing_live_lambda = False
            return values

    def _paper_gains(self) -> None:
        base = DashboardSettings()
        settings = self.store.update(
            surface_gain=base.surface_gain, smc_switching_gain=base.smc_switching_gain,
            eso_switching_gain=base.eso_switching_gain, reaching_gain=base.reaching_gain,
            observer_bandwidth=base.observer_bandwidth,
        )  # fmt: skip
        for name in ("surface_gain", "reaching_gain", "observer_bandwidth"):
            for j, slider in enumerate(self.sliders[name]):
                slider.value = float(getattr(settings, name)[j])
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

    def _on_load_settings(self, _event: object) -> None:
        upload = self.load_button.value
        try:
            self.load_settings(upload.content.decode("utf-8"), upload.name)
        except (ValueError, UnicodeDecodeError) as exc:
            self.load_md.content = f"**Not loaded:** {exc}"
        else:
            self.load_md.content = f"Loaded {upload.name}; the run restarted from it."

    def load_settings(self, text: str, source: str = "settings") -> DashboardSettings:
        """Apply a settings file's text and restart the run from it (ParameterError if
        the file is refused; nothing changes then)."""
        run = parse_settings(text, source)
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
        for name in ("surface_gain", "reaching_gain", "observer_bandwidth"):
            for j, slider in enumerate(self.sliders[name]):
                slider.value = float(getattr(settings, name)[j])
        for name in ("boundary_layer", "disturbance_gain", "payload_mass"):
            self.sliders[name][0].value = float(getattr(settings, name))
        self._sync_switching_sliders(settings)

    def _sync_command(self, settings: DashboardSettings) -> None:
        try:
            run = run_settings(settings, step=self.config.simulation.step)
        except ValueError as exc:
            text = f"(no equivalent command: {exc})"
        else:
            text = f"Same run from the command line:\n\n```\n{run.command_line()}\n```"
        if self.command_md.content != text:
            self.command_md.content = text

    # -- drawing -------------------------------------------------------------------------
    def _publish_loop(self) -> None:
        cfg = self.config
        frame_dt = 1.0 / cfg.frame_rate
        next_plot = next_readout = 0.0
        last_time = math.nan
        last_payload = math.nan
        h = cfg.simulation.step
        while not self._stop.is_set():
            start = time.monotonic()
            try:
                row = self.sim.history.latest()
                if row is not None and row["time"] != last_time:
                    last_time = float(row["time"])
                    payload = self.store.status().plant
                    m = payload.payload_mass if payload is not None else None
                    with self.server.atomic():
                        self.arm.update(
                            (row["q1"], row["q2"], row["q3"]),
                            m if m is not None and m != last_payload else None,
                        )
                        self.ghost.update((row["qd1"], row["qd2"], row["qd3"]))
                    last_payload = m if m is not None else last_payload
                if start >= next_plot:
                    next_plot = start + 1.0 / cfg.plot_rate
                    rows = self.sim.history.last(round(cfg.plots.window / h))
                    if len(rows) >= 2:
                        trail = rows[rows["time"] >= rows["time"][-1] - cfg.trail_length]
                        # on a fixed grid of steps (not from the slice's start), so that
                        # consecutive updates share their poses (WristTrails keeps them)
                        trail = sampled(trail, max(1, round(0.02 / h)), h)
                        q = np.column_stack([trail[f"q{i}"] for i in (1, 2, 3)])
                        qd = np.column_stack([trail[f"qd{i}"] for i in (1, 2, 3)])
                        with self.server.atomic():
                            self.plots.update(rows)
                            self.trails.update(q, qd)
                if start >= next_readout:
                    next_readout = start + 1.0 / cfg.readout_rate
                    self._update_readouts()
            except Exception as exc:  # drawing must never stop; show what went wrong
                self.refused_md.content = f"**Drawing error:** {type(exc).__name__}: {exc}"
            self._stop.wait(max(0.0, frame_dt - (time.monotonic() - start)))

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
                   settings.observer_bandwidth)  # fmt: skip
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
