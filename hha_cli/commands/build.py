"""``hha build-fmu`` and ``hha build-ssp``: the FMUs (plant, controller, demo plant) and
the closed loop as an SSP archive.

``hha build-fmu`` writes the pythonfmu plant FMU ``build/HHA.fmu`` (model identifier
``HHA``, with the compiled plant step in its resources when a C compiler is found);
``hha build-fmu --native`` writes the native plant FMU ``build/HHA_native.fmu`` (model
identifier ``HHA_native``, no Python needed to run it), with a binary for this host and
for each platform a cross compiler is found for (``--platforms`` chooses). Different
identifiers and file names, so both can sit side by side and be loaded in one process.
"""

from __future__ import annotations

import argparse

from hha_cli import args as cli_args


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the FMU subcommands to the ``hha`` parser."""
    _register_build_fmu(subparsers)
    _register_ssp(subparsers)
    _register_core(subparsers)


def _register_ssp(subparsers: argparse._SubParsersAction) -> None:
    ssp = subparsers.add_parser(
        "build-ssp",
        help="build the closed loop (controller FMU + plant FMU) as an SSP 1.0 archive",
        description="Write an .ssp archive holding the controller FMU, the plant FMU and "
        "a SystemStructure.ssd wiring q, dq from the plant to the controller and tau back, "
        "with the paper's parameter values (FMUs are built when stale).",
    )
    ssp.add_argument("--demo-plant", action="store_true",
                     help="use the demo plant MassDamper3 (FSMC-ESO with a matching "
                     "mass-damper-load nominal model) instead of the HHA arm")  # fmt: skip
    ssp.add_argument("--python", action="store_true",
                     help="bundle the pythonfmu FMUs (HHAController.fmu with HHA.fmu or "
                     "MassDamper3.fmu) instead of the native ones (the default: "
                     "HHAController_native.fmu with HHA_native.fmu or MassDamper3_native.fmu, "
                     "no Python needed to run the SSP)")  # fmt: skip
    ssp.add_argument("--fmu", type=cli_args.fmu_argument, default=None, metavar="FMU",
                     help="plant FMU of the HHA loop: 'native' (the default, "
                     "build/HHA_native.fmu), 'python' (build/HHA.fmu) or an FMU file with the "
                     "HHA plant's variables")  # fmt: skip
    ssp.add_argument("-o", "--output", type=cli_args.output_file, default=None, metavar="PATH",
                     help="SSP file to write, must end in .ssp (default: "
                     "build/HHA_closed_loop.ssp or build/MassDamper3_closed_loop.ssp)")  # fmt: skip
    ssp.set_defaults(func=_run_build_ssp)


def _register_core(subparsers: argparse._SubParsersAction) -> None:
    core = subparsers.add_parser(
        "build-core",
        help="compile the controllers' C cores into the packages (the nominal model, "
        "the fuzzy hot path, the whole control law and the compiled closed loop; "
        "scripts/setup.sh runs it)",
        description="Compile hha_plant/c into hha_plant/_build (the plant step and the "
        "nominal inverse dynamics) and hha_ctrl/c into hha_ctrl/_build (the fuzzy "
        "scheduler's exact hot path and the whole control law in C), where the controllers "
        "load them, and hha_experiments/c into hha_experiments/_build (the compiled closed "
        "loop of --engine compiled); only those missing or built from other sources (by "
        "content), unless --force. Without them the controllers run the Python reference "
        "(and say so); HHA_CTRL_CORE=python forces that.",
    )
    core.add_argument("--force", action="store_true", help="rebuild even if up to date")
    core.set_defaults(func=_run_build_core)


def _register_build_fmu(subparsers: argparse._SubParsersAction) -> None:
    """Add ``hha build-fmu``."""
    parser = subparsers.add_parser(
        "build-fmu",
        help="build an FMU (FMI 2.0 co-simulation): the plant HHA (default), the native "
        "plant HHA_native, the controller HHAController or the demo plant MassDamper3",
        description="Build HHA.fmu from fmu/hha_slave.py and hha_plant with pythonfmu, with "
        "the compiled plant step in its resources if a C compiler is found (always "
        "rebuilds; commands that need the FMU build it only when it is stale). --native "
        "builds HHA_native.fmu: the plant and the FMI functions in C, no Python needed. "
        "--controller builds the controller FMU, --demo-plant the mass-damper demo plant.",
    )
    parser.add_argument("--native", action="store_true",
                        help="build the native FMU (C only, needs gcc): HHA_native.fmu, with "
                        "--controller HHAController_native.fmu, with --demo-plant "
                        "MassDamper3_native.fmu")  # fmt: skip
    which = parser.add_mutually_exclusive_group()
    which.add_argument("--controller", action="store_true",
                       help="build HHAController.fmu (SMC, SMC-ESO, FSMC-ESO)")  # fmt: skip
    which.add_argument("--demo-plant", action="store_true",
                       help="build MassDamper3.fmu (3 mass-damper joints with a load)")  # fmt: skip
    parser.add_argument(
        "-o", "--output", type=cli_args.output_file, default=None, metavar="PATH",
        help="FMU file to write, must end in .fmu (default: build/<model identifier>.fmu "
        "in the project)",
    )  # fmt: skip
    parser.add_argument(
        "--platforms", type=cli_args.platform_list, default=None, metavar="LIST",
        help="with --native: the FMI platforms to carry binaries for, comma-separated "
        "(linux64, win64, darwin64; each needs its compiler here: win64 the mingw-w64 "
        "cross compiler). Default: this host's and every one whose cross compiler is found",
    )  # fmt: skip
    parser.set_defaults(func=_run_build_fmu)


def _native_platforms(args: argparse.Namespace) -> tuple[str, ...] | None:
    """The platforms to build the native FMU for (``None``: the defaults, after one line
    per platform left out for want of its cross compiler); ``ValueError`` or
    ``CompilerNotFoundError`` for a ``--platforms`` that cannot be built here."""
    from fmu import native

    if args.platforms is not None:
        return native.check_platforms(args.platforms)
    for name, why in native.missing_platforms().items():
        print(f"note: {name} left out: {why}")
    return None


def _fmu_builder(args: argparse.Namespace):
    """``(default path, builder(dest))`` of the FMU ``args`` ask for; ``ValueError`` or
    ``CompilerNotFoundError`` for ``--platforms`` that cannot be built here."""
    from functools import partial

    from fmu import build, native, native_twins

    if args.platforms is not None and not args.native:
        raise ValueError("--platforms applies to --native only")
    if args.native and (args.controller or args.demo_plant):
        twin = native_twins.CONTROLLER if args.controller else native_twins.DEMO_PLANT
        return native_twins.default_twin_path(twin), partial(
            native_twins.build_twin_fmu, twin, platforms=_native_platforms(args))  # fmt: skip
    if args.native:
        platforms = _native_platforms(args)
        return native.default_native_fmu_path(), partial(native.build_native_fmu,
                                                         platforms=platforms)  # fmt: skip
    if args.controller:
        return build.default_controller_fmu_path(), build.build_controller_fmu
    if args.demo_plant:
        return build.default_demo_plant_fmu_path(), build.build_demo_plant_fmu
    return build.default_fmu_path(), build.build_fmu


def _run_build_fmu(args: argparse.Namespace) -> int:
    import time
    import warnings

    from fmu import build, native
    from fmu.compiler import CompileError, CompilerNotFoundError

    try:
        default, builder = _fmu_builder(args)
    except ValueError as exc:
        print(f"hha build-fmu: {exc}")
        return 2
    except CompilerNotFoundError as exc:
        print(f"hha build-fmu: --platforms: {exc}")
        return 2
    dest = default if args.output is None else args.output
    if dest.suffix != ".fmu":
        print(f"hha build-fmu: -o/--output must end in .fmu, got {str(dest)!r}")
        return 2
    dest.parent.mkdir(parents=True, exist_ok=True)
    print(f"building {dest} ...", flush=True)
    start = time.perf_counter()
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", build.CoreWarning)
            path = builder(dest)
    except (CompilerNotFoundError, CompileError) as exc:
        print(f"hha build-fmu: {exc}")
        return 1
    for warning in caught:
        print(f"warning: {warning.message}")
    size_kb = path.stat().st_size / 1024
    core = ""
    if builder is build.build_fmu:
        core = " (pure-Python plant)" if caught else " (with the compiled plant step)"
    elif args.native:
        core = f" ({', '.join(native.fmu_platforms(path))})"
    print(f"wrote {path}{core} ({size_kb:.0f} kB) in {time.perf_counter() - start:.1f} s")
    return 0


def _run_build_ssp(args: argparse.Namespace) -> int:
    import time

    from fmu.compiler import CompileError, CompilerNotFoundError
    from fmu.select import resolve_fmu
    from fmu.ssp import build_ssp, default_ssp_path, loop_fmus

    plant = "demo" if args.demo_plant else "hha"
    dest = default_ssp_path(plant) if args.output is None else args.output
    if dest.suffix != ".ssp":
        print(f"hha build-ssp: -o/--output must end in .ssp, got {str(dest)!r}")
        return 2
    if args.demo_plant and args.fmu is not None:
        print("hha build-ssp: --fmu chooses the HHA plant; it cannot be combined with --demo-plant")
        return 2
    dest.parent.mkdir(parents=True, exist_ok=True)
    print(f"building {dest} ...", flush=True)
    start = time.perf_counter()
    try:
        controller_fmu, plant_fmu = loop_fmus(plant, python=args.python)
        if args.fmu is not None:
            plant_fmu = resolve_fmu(args.fmu)
        path = build_ssp(dest, plant, fmus=(controller_fmu, plant_fmu))
    except ValueError as exc:
        from hha_cli.messages import user_words

        print(f"hha build-ssp: {user_words(exc)}")
        return 2
    except (CompilerNotFoundError, CompileError) as exc:
        print(f"hha build-ssp: {exc} (or use --python)")
        return 1
    size_kb = path.stat().st_size / 1024
    print(f"wrote {path} ({size_kb:.0f} kB) in {time.perf_counter() - start:.1f} s")
    return 0


def _run_build_core(args: argparse.Namespace) -> int:
    from fmu.compiler import CompileError, CompilerNotFoundError, build_package_cores
    from hha_experiments.engine import engine_sources

    try:
        built = build_package_cores(force=args.force, extra=[engine_sources()])
    except (CompilerNotFoundError, CompileError) as exc:
        print(f"hha build-core: {exc}")
        return 1
    for library, rebuilt in built:
        print(f"{'built' if rebuilt else 'up to date'}: {library}")
    return 0
