"""The native FMUs on Windows (issue 26): every native FMU of ``fmu.native.NATIVE_FMUS``
carries ``binaries/win64/<id>.dll`` cross-compiled with mingw-w64 beside its linux64
binary; each DLL imports only system DLLs, exports the FMI functions of the linux64
binary, passes fmpy's validation, and runs under Wine in the portable C host
(``tests/fmu_hosts/fmi2_host.c`` cross-compiled for win64) on the paper scenario.

The paper scenario reaches the plant FMUs as the thrust each controller applied in the
linux64 closed loop (``run_cosimulation`` through ``HHA_native``), replayed step by step
by the C host on both platforms. On linux64 the replay gives the closed loop's q bit for
bit. The win64 binary's q differs from the linux64 one's by as much as the linux64 binary's
own q moves when every thrust is raised by one unit in the last place: the math functions
(mingw-w64's sin, cos, atan2, pow linked into the DLL and msvcrt's acos, against glibc's)
differ in the last bit for some arguments, and the open-loop replay of a sliding-mode
thrust through the stick-slip friction amplifies any last-bit difference the same way.
The test holds the win64 difference to at most 3 times that one-ulp spread (measured
0.85 to 1.44 times) and below 0.2 mm.

Wine runs headless (no display, ``WINEDEBUG=-all``) in a fresh prefix inside the test's
temporary directory; its server is stopped when the module's tests end.
"""

from __future__ import annotations

import os
import re
import shutil
import struct
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest

from fmu.native import NATIVE_FMUS, NATIVE_MODEL_IDENTIFIER, NativeFmu

HOSTS = Path(__file__).resolve().parent / "fmu_hosts"
CROSS = "x86_64-w64-mingw32-gcc"
PLATFORMS = ("linux64", "win64")
CONTROLLERS = ("smc", "smc-eso", "fsmc-eso")
#: The DLLs a win64 binary may import: the system's C runtime and KERNEL32.
SYSTEM_DLLS = {"kernel32.dll", "msvcrt.dll"}
#: win64 q against linux64 q: at most this many times the one-ulp spread, and below 0.2 mm.
SPREAD_FACTOR, Q_BOUND = 3.0, 2e-4  # 1, m
#: (FMU, controller) runs of the paper's thrusts: every FMU with the plant's interface (tau
#: in, q and dq out) under each controller's thrusts, the floor (an empty plant) under one.
PAPER_RUNS = [(f, c) for f in NATIVE_FMUS for c in CONTROLLERS
              if f.role == "plant" or (f.role == "floor" and c == CONTROLLERS[0])]  # fmt: skip
HOST_FLAGS = ("-std=c99", "-O1", "-Wall", "-Wextra", "-Werror")


def _ids(fmus: list[NativeFmu]) -> list[str]:
    return [f.identifier for f in fmus]


def _need(tool: str) -> str:
    path = shutil.which(tool)
    assert path, f"{tool} is not on PATH: scripts/setup.sh --test installs it"
    return path


@pytest.fixture(scope="module")
def built(tmp_path_factory: pytest.TempPathFactory, native_fmu_path: Path,
          ) -> dict[str, tuple[Path, Path]]:  # fmt: skip
    """Every native FMU built for linux64 and win64: identifier -> (FMU file, extracted).
    HHA_native is the session's build (default platforms: both, with the cross compiler)."""
    from fmu.native import fmu_platforms

    _need(CROSS)
    root = tmp_path_factory.mktemp("native_win64")
    out = {}
    for fmu in NATIVE_FMUS:
        if fmu.identifier == NATIVE_MODEL_IDENTIFIER and fmu_platforms(native_fmu_path) == (
                PLATFORMS):  # fmt: skip
            path = native_fmu_path
        else:
            path = fmu.build(root / f"{fmu.identifier}.fmu", platforms=PLATFORMS)
        with zipfile.ZipFile(path) as zf:
            zf.extractall(root / fmu.identifier)
        out[fmu.identifier] = (path, root / fmu.identifier)
    return out


@pytest.fixture(scope="module")
def hosts(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The C host for linux64 (gcc) and win64 (mingw-w64), both warning-free."""
    out_dir = tmp_path_factory.mktemp("hosts")
    commands = {
        "linux64": [_need("gcc"), *HOST_FLAGS, "-o", str(out_dir / "fmi2_host"),
                    str(HOSTS / "fmi2_host.c"), "-ldl", "-lm"],
        "win64": [_need(CROSS), *HOST_FLAGS, "-static-libgcc", "-o",
                  str(out_dir / "fmi2_host.exe"), str(HOSTS / "fmi2_host.c")],
    }  # fmt: skip
    for command in commands.values():
        run = subprocess.run(command, capture_output=True, text=True, timeout=120)
        assert run.returncode == 0, run.stdout + run.stderr
    return {"linux64": out_dir / "fmi2_host", "win64": out_dir / "fmi2_host.exe"}


@pytest.fixture(scope="module")
def wine(tmp_path_factory: pytest.TempPathFactory, hosts: dict[str, Path]):
    """Run a win64 program under Wine: ``wine(args) -> CompletedProcess`` (text, stdout
    with Unix line ends). A fresh prefix in a temporary folder, no display, no debug
    output, Mono and Gecko not installed; the prefix is created by the first run (here)."""
    home = tmp_path_factory.mktemp("wine")
    env = {"PATH": os.environ.get("PATH", "/usr/bin:/bin"), "HOME": str(home),
           "WINEPREFIX": str(home / "prefix"), "WINEDEBUG": "-all", "WINEARCH": "win64",
           "WINEDLLOVERRIDES": "mscoree,mshtml="}  # fmt: skip
    program = _need("wine")

    def run(args: list[str]) -> subprocess.CompletedProcess:
        done = subprocess.run([program, *args], env=env, capture_output=True, timeout=600,
                              cwd=home)  # fmt: skip
        return subprocess.CompletedProcess(done.args, done.returncode,
                                           done.stdout.decode().replace("\r\n", "\n"),
                                           done.stderr.decode(errors="replace"))  # fmt: skip

    try:
        first = run([str(hosts["win64"])])  # creates the prefix; the usage line, exit 2
        assert first.returncode == 2 and "usage:" in first.stderr, first.stderr
        yield run
    finally:
        subprocess.run([shutil.which("wineserver") or "wineserver", "-k"], env=env,
                       capture_output=True, timeout=60)  # fmt: skip


def _windows_path(path: Path) -> str:
    """The path as a Windows program under Wine sees it (drive Z: is the root)."""
    return "Z:" + str(path).replace("/", "\\")


@pytest.fixture(scope="module")
def paper_thrusts(native_fmu_path: Path, tmp_path_factory: pytest.TempPathFactory):
    """Per controller: (thrust file, q of the linux64 closed loop, shape (steps + 1, 3))."""
    from hha_ctrl.controllers import make_controller
    from hha_experiments.cosim import CosimConfig, run_cosimulation

    out_dir = tmp_path_factory.mktemp("paper_thrusts")
    out = {}
    for name in CONTROLLERS:
        data = run_cosimulation(native_fmu_path, make_controller(name), CosimConfig()).data
        tau = np.column_stack([data[f"tau{j}"] for j in (1, 2, 3)])
        q = np.column_stack([data[f"q{j}"] for j in (1, 2, 3)])
        out[name] = (_thrust_file(tau[:-1], out_dir / f"{name}.txt"), q, tau[:-1])
    return out


def _thrust_file(tau: np.ndarray, path: Path) -> Path:
    """The host's --thrusts file: per step three doubles as 16 hex digits of their bits."""
    lines = (" ".join(struct.pack(">d", float(x)).hex() for x in row) for row in tau)
    path.write_text("\n".join(lines) + "\n")
    return path


def _rows(stdout: str) -> np.ndarray:
    rows = [line.split()[1:] for line in stdout.splitlines() if line.startswith("ROW ")]
    return np.array(rows, dtype=float)


def _replay(hosts, wine, fmu_dir: Path, thrusts: Path, steps: int, platform: str) -> np.ndarray:
    """The host's rows (t, q1..3, dq1..3) for the thrusts of ``thrusts`` on ``platform``."""
    args = [str(steps * 1e-3), "0.001", "0", "0", "0", "--thrusts"]
    if platform == "win64":
        run = wine([str(hosts["win64"]), _windows_path(fmu_dir), *args, _windows_path(thrusts)])
    else:
        command = ["env", "-i", str(hosts["linux64"]), str(fmu_dir), *args, str(thrusts)]
        run = subprocess.run(command, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    rows = _rows(run.stdout)
    assert rows.shape == (steps + 1, 7)
    return rows


@pytest.mark.parametrize("fmu", NATIVE_FMUS, ids=_ids(NATIVE_FMUS))
def test_every_native_fmu_carries_both_platforms_and_validates(fmu: NativeFmu, built) -> None:
    from fmpy.validation import validate_fmu

    from fmu.native import fmu_platforms

    path, _ = built[fmu.identifier]
    assert fmu_platforms(path) == PLATFORMS
    with zipfile.ZipFile(path) as zf:
        names = set(zf.namelist())
    assert {f"binaries/linux64/{fmu.identifier}.so",
            f"binaries/win64/{fmu.identifier}.dll"} <= names  # fmt: skip
    assert validate_fmu(str(path)) == []


def _objdump(binary: Path) -> str:
    objdump = shutil.which("x86_64-w64-mingw32-objdump") or _need("objdump")
    run = subprocess.run([objdump, "-p", str(binary)], capture_output=True, text=True,
                         timeout=60, check=True)  # fmt: skip
    return run.stdout


@pytest.mark.parametrize("fmu", NATIVE_FMUS, ids=_ids(NATIVE_FMUS))
def test_win64_dll_imports_only_system_dlls(fmu: NativeFmu, built) -> None:
    """``objdump -p``: the DLL imports KERNEL32 and msvcrt only (libgcc is linked in), and
    exports exactly the FMI functions the linux64 binary exports."""
    _, fmu_dir = built[fmu.identifier]
    text = _objdump(fmu_dir / "binaries" / "win64" / f"{fmu.identifier}.dll")
    imported = {name.lower() for name in re.findall(r"DLL Name: (\S+)", text)}
    assert imported and imported <= SYSTEM_DLLS, imported
    exported = set(re.findall(r"\]\s+(fmi2[A-Z]\w+)", text))
    nm = subprocess.run([_need("nm"), "-D", "--defined-only", str(fmu_dir / "binaries" /
                         "linux64" / f"{fmu.identifier}.so")], capture_output=True,
                        text=True, check=True, timeout=60)  # fmt: skip
    assert exported == set(re.findall(r" T (fmi2[A-Z]\w+)", nm.stdout))
    assert len(exported) == 34  # every FMI 2.0 co-simulation and common function


@pytest.mark.parametrize(("fmu", "controller"), PAPER_RUNS,
                         ids=[f"{f.identifier}-{c}" for f, c in PAPER_RUNS])  # fmt: skip
def test_paper_scenario_under_wine_agrees_with_linux64(fmu: NativeFmu, controller: str, built,
                                                       hosts, wine, paper_thrusts,
                                                       tmp_path: Path) -> None:  # fmt: skip
    """The paper scenario's thrusts through each platform's binary: linux64 gives the closed
    loop's q bit for bit; win64's q is within SPREAD_FACTOR times the linux64 binary's own
    spread under a one-ulp rise of every thrust, and below Q_BOUND."""
    thrusts, loop_q, tau = paper_thrusts[controller]
    _, fmu_dir = built[fmu.identifier]
    steps = len(tau)
    linux = _replay(hosts, wine, fmu_dir, thrusts, steps, "linux64")
    win = _replay(hosts, wine, fmu_dir, thrusts, steps, "win64")
    np.testing.assert_array_equal(win[:, 0], linux[:, 0])  # t = n h on both
    if fmu.identifier == NATIVE_MODEL_IDENTIFIER:
        np.testing.assert_array_equal(linux[:, 1:4], loop_q)
    raised = _thrust_file(np.nextafter(tau, np.inf), tmp_path / "raised.txt")
    spread = np.abs(_replay(hosts, wine, fmu_dir, raised, steps, "linux64") - linux)[:, 1:4].max()
    difference = np.abs(win - linux)[:, 1:4].max()
    print(f"{fmu.identifier} {controller}: max |q_win64 - q_linux64| = {difference:.3g} m, "
          f"one-ulp spread on linux64 {spread:.3g} m")
    assert difference <= SPREAD_FACTOR * spread and difference < Q_BOUND
    if spread == 0.0:  # an empty plant: nothing for round-off to move
        np.testing.assert_array_equal(win, linux)


def test_messages_and_refused_steps_are_the_same_under_wine(built, hosts, wine) -> None:
    """Bad inputs (NaN, inf, zero and negative step, leaving the stroke): the same statuses
    and the same message text, character for character, on both platforms."""
    _, fmu_dir = built[NATIVE_MODEL_IDENTIFIER]
    args = ["1.0", "0.001", "-16.7", "-6.2", "12.6", "--bad-inputs"]
    linux = subprocess.run(["env", "-i", str(hosts["linux64"]), str(fmu_dir), *args],
                           capture_output=True, text=True, timeout=120)  # fmt: skip
    win = wine([str(hosts["win64"]), _windows_path(fmu_dir), *args])
    assert linux.returncode == win.returncode == 0, win.stdout + win.stderr
    assert sum(line.startswith("CASE") for line in win.stdout.splitlines()) == 5
    assert win.stdout == linux.stdout


#: win64 q against linux64 q in the closed loop of two native FMUs, m.
LOOP_Q_BOUND = 1e-12
#: (controller, plant) pairs of native FMUs for the closed loop under Wine: the arm, and
#: the demo plant with the controller's mass-damper-load nominal model.
LOOPS = [(c, p) for c in NATIVE_FMUS if c.role == "controller" for p in NATIVE_FMUS
         if p.role in ("plant", "demo-plant")]  # fmt: skip
#: The controller parameters (NAME=INTEGER for fmi2_loop) of the loop with each plant role.
LOOP_PARAMETERS = {"plant": [], "demo-plant": ["nominal_model=2"]}


@pytest.mark.parametrize(("controller", "plant"), LOOPS,
                         ids=[f"{c.identifier}-{p.identifier}" for c, p in LOOPS])  # fmt: skip
def test_closed_loop_of_native_fmus_under_wine(controller: NativeFmu, plant: NativeFmu, built,
                                               tmp_path: Path, wine) -> None:  # fmt: skip
    """The closed-loop C master (fmi2_loop.c) on each platform couples a native controller
    FMU (its default controller) with a native plant FMU over the paper's 4 s at 1 ms:
    every call returns fmi2OK under Wine and q stays within LOOP_Q_BOUND of the linux64
    loop's. Closed, the loop pulls the arm back onto the trajectory, so last-bit
    differences of the math functions stay last-bit (unlike the open-loop replay)."""
    exe = {"linux64": tmp_path / "fmi2_loop", "win64": tmp_path / "fmi2_loop.exe"}
    for platform, compiler, extra in (("linux64", "gcc", ("-ldl", "-lm")),
                                      ("win64", CROSS, ("-static-libgcc",))):  # fmt: skip
        subprocess.run([_need(compiler), *HOST_FLAGS, "-o", str(exe[platform]),
                        str(HOSTS / "fmi2_loop.c"), *extra], check=True, timeout=120)  # fmt: skip
    dirs = [built[f.identifier][1] for f in (controller, plant)]
    extra = LOOP_PARAMETERS[plant.role]
    linux = subprocess.run(["env", "-i", str(exe["linux64"]), *map(str, dirs), "4.0", "0.001",
                            *extra], capture_output=True, text=True, timeout=300)  # fmt: skip
    win = wine([str(exe["win64"]), *map(_windows_path, dirs), "4.0", "0.001", *extra])
    assert linux.returncode == 0 and win.returncode == 0, win.stdout[-2000:] + win.stderr
    a, b = _rows(linux.stdout), _rows(win.stdout)
    assert a.shape == b.shape == (4001, 10)
    difference = np.abs(a - b)[:, 1:4].max()
    print(f"{controller.identifier} + {plant.identifier}: max |q_win64 - q_linux64| = "
          f"{difference:.3g} m")
    assert difference < LOOP_Q_BOUND


def test_loop_host_compiles_warning_free_for_win64(tmp_path: Path) -> None:
    """The closed-loop C master builds for win64 too (it runs a native controller FMU with
    a native plant FMU; on linux64 test_controller_fmu.py runs it)."""
    run = subprocess.run([_need(CROSS), *HOST_FLAGS, "-static-libgcc", "-o",
                          str(tmp_path / "fmi2_loop.exe"), str(HOSTS / "fmi2_loop.c")],
                         capture_output=True, text=True, timeout=120)  # fmt: skip
    assert run.returncode == 0, run.stdout + run.stderr
    imported = {n.lower() for n in re.findall(r"DLL Name: (\S+)",
                                              _objdump(tmp_path / "fmi2_loop.exe"))}  # fmt: skip
    assert imported <= SYSTEM_DLLS


def test_build_fmu_platforms(tmp_path: Path, monkeypatch, capsys) -> None:
    """``hha build-fmu --native``: win64 is added when the cross compiler is found and left
    out with one line when not; ``--platforms`` refuses unknown and unavailable platforms
    in one line (exit 2), and applies to --native only."""
    import dataclasses

    from fmu import compiler
    from fmu.native import default_platforms, fmu_platforms
    from hha_cli import main

    _need(CROSS)
    assert default_platforms() == PLATFORMS
    with pytest.raises(SystemExit) as exited:
        main(["build-fmu", "--native", "--platforms", "linux64,mac", "-o", str(tmp_path / "x")])
    assert exited.value.code == 2
    assert "argument --platforms: unknown platform 'mac' (known: linux64, darwin64, win64)" in (
        capsys.readouterr().err)  # fmt: skip
    assert main(["build-fmu", "--platforms", "win64"]) == 2
    assert capsys.readouterr().out == "hha build-fmu: --platforms applies to --native only\n"
    no_cross = dataclasses.replace(compiler.PLATFORMS["win64"], cross=("no-such-mingw-gcc",))
    monkeypatch.setitem(compiler.PLATFORMS, "win64", no_cross)
    assert main(["build-fmu", "--native", "--platforms", "win64", "-o",
                 str(tmp_path / "w.fmu")]) == 2  # fmt: skip
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 1 and out[0].startswith("hha build-fmu: --platforms: no cross compiler "
                                               "for win64 found (looked for no-such-mingw-gcc)")
    assert not (tmp_path / "w.fmu").exists()
    assert main(["build-fmu", "--native", "-o", str(tmp_path / "n.fmu")]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("note: win64 left out: no cross compiler for win64 found")
    assert "apt-get install gcc-mingw-w64-x86-64" in out[0]
    assert out[-1].startswith(f"wrote {tmp_path / 'n.fmu'} (linux64) (")
    assert fmu_platforms(tmp_path / "n.fmu") == ("linux64",)


def test_ensure_native_fmu_rebuilds_one_without_a_platform(tmp_path: Path, monkeypatch) -> None:
    """A native FMU newer than its sources but built before the cross compiler was
    installed (no binaries/win64/) is rebuilt; one with both platforms is kept."""
    from fmu import native

    _need(CROSS)
    calls = []
    monkeypatch.setattr(native, "build_native_fmu", lambda path: calls.append(path) or path)
    path = tmp_path / "HHA_native.fmu"
    for platforms in (("linux64",), PLATFORMS):
        with zipfile.ZipFile(path, "w") as zf:
            for platform in platforms:
                zf.writestr(native.binary_path("HHA_native", platform), b"")
        assert native.ensure_native_fmu(path) == path
    assert calls == [path]


@pytest.mark.parametrize("fmu", NATIVE_FMUS, ids=_ids(NATIVE_FMUS))
def test_sources_compile_pedantic_for_win64(fmu: NativeFmu, built, tmp_path: Path) -> None:
    """Each FMU's sources/ as the win64 build sees them: C99 under -pedantic -Wall -Wextra
    -Werror (tests/test_plant_generated.py does the same with the host's gcc)."""
    from fmu.compiler import PLATFORMS
    from fmu.native import fmi_headers_dir

    sources = built[fmu.identifier][1] / "sources"
    defines = [f for f in PLATFORMS["win64"].flags if f.startswith("-D")]
    for source in sorted(sources.glob("*.c")):
        command = [_need(CROSS), "-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-O2",
                   *defines, "-c", f"-I{sources}", f"-I{fmi_headers_dir()}", "-o",
                   str(tmp_path / "x.o"), str(source)]  # fmt: skip
        run = subprocess.run(command, capture_output=True, text=True, timeout=120)
        assert run.returncode == 0, run.stderr
