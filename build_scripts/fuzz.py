#!/usr/bin/env python3
"""Fuzzing the parsers: the machine-data loader and the FMU-state deserializer of each FMU, with
libFuzzer (clang) and ASan+UBSan (tests/fuzz/).

    python build_scripts/fuzz.py                 every target, >= 1,000,000 executions each (make fuzz)
    python build_scripts/fuzz.py --runs 20000    a shorter run
    python build_scripts/fuzz.py --targets machine_data

Each target's working corpus (build/fuzz/corpus/<target>/) starts from seeds written by the
project's own code (a small machine-data file from gen_machine_data.py and the corruptions of
tests/md_corruptions.py; FMU states serialized by the FMUs after real steps) and the regression
corpus tests/fuzz/regression/<target>/. A crash is minimised (libFuzzer -minimize_crash), copied
into the regression corpus, and the run fails; at the end the corpus is minimised (-merge) and the
executions, the coverage (edges of the instrumented code) and the findings are printed.

libFuzzer comes with clang's runtime: clang-14 and libclang-rt-14-dev on Debian. Without them the
script says so and, as root with apt-get, installs them (--no-install: skip instead).
"""

from __future__ import annotations

import argparse
import hashlib
import os
import re
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "build_scripts"))
import build_fmu  # noqa: E402

FUZZ_DIR = ROOT / "tests" / "fuzz"
REGRESSION = FUZZ_DIR / "regression"
WORK = ROOT / "build" / "fuzz"
TARGETS = ["machine_data", "state_SRMPlant", "state_DPTCController"]
SANITIZE = ["-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-g", "-O1", "-fno-omit-frame-pointer"]
MAX_LEN = 8192  # the machine-data seeds are about 5.3 kB, states under 1 kB
CLANGS = ["clang-14", "clang"]


@dataclass
class Report:
    target: str
    runs: int
    cov: int
    features: int
    edges: int
    corpus: int
    seconds: float
    findings: list[str]

    def line(self) -> str:
        share = f" of {self.edges} ({100.0 * self.cov / self.edges:.1f} %)" if self.edges else ""
        found = ", ".join(self.findings) if self.findings else "no finding"
        return (
            f"{self.target}: {self.runs} executions in {self.seconds:.0f} s, coverage {self.cov} edges{share}, "
            f"{self.features} features, minimised corpus {self.corpus} inputs; {found}"
        )


def sources(target: str) -> tuple[list[Path], list[Path]]:
    """(C files, include folders) of a target, the harness first."""
    if target == "machine_data":
        machine = ROOT / "fmu_src" / "machine"
        return [FUZZ_DIR / "fuzz_machine_data.c", machine / "machine_data.c"], [machine]
    model = target.split("_", 1)[1]
    staged = ROOT / "build" / "release" / model / "src"  # what build_fmu.py compiled into dist/<model>.fmu
    if not staged.is_dir():
        raise SystemExit(f"fuzz: {staged} is missing: build the FMUs first (make fmus)")
    return [FUZZ_DIR / "fuzz_state.c", *sorted(staged.glob("*.c"))], [staged]


def clang() -> str | None:
    for name in CLANGS:
        path = shutil.which(name)
        if path:
            probe = WORK / "probe.c"
            WORK.mkdir(parents=True, exist_ok=True)
            probe.write_text("int LLVMFuzzerTestOneInput(const char *d, unsigned long n) { return d && n; }\n")
            ok = subprocess.run([path, "-fsanitize=fuzzer", str(probe), "-o", str(WORK / "probe")], capture_output=True)
            if ok.returncode == 0:
                return path
    return None


def install_clang() -> str:
    """Installs clang-14 and its runtime with apt-get when allowed here; the reason if not."""
    if not shutil.which("apt-get") or os.geteuid() != 0:
        return "clang with libFuzzer is not installed (apt-get install clang-14 libclang-rt-14-dev, as root)"
    env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
    result = subprocess.run(
        ["apt-get", "install", "-y", "-qq", "clang-14", "libclang-rt-14-dev"], capture_output=True, text=True, env=env
    )
    if result.returncode != 0:
        return f"apt-get could not install clang-14 libclang-rt-14-dev: {result.stderr.strip()[-300:]}"
    return ""


def build(target: str, compiler: list[str], flags: list[str], out: Path, extra: list[Path] = ()) -> Path:
    """The target, with `extra` C files, by build_fmu's compile_program (the FMUs' strict warnings)."""
    files, include = sources(target)
    return build_fmu.compile_program(
        [*files, *extra], out, include=include, flags=flags, libs=["-lm"], compiler=compiler, host=False
    )


def build_libfuzzer(target: str, clang_path: str) -> Path:
    return build(target, [clang_path], ["-fsanitize=fuzzer", *SANITIZE], WORK / "bin" / target)


def build_replay(target: str, out_dir: Path) -> Path:
    """The target with tests/fuzz/replay.c as main, by $CC (gcc): no clang needed."""
    return build(target, build_fmu.c_compiler(), SANITIZE, out_dir / f"replay_{target}", [FUZZ_DIR / "replay.c"])


def resources_env(target: str) -> dict[str, str]:
    env = dict(os.environ)
    env.pop("LD_PRELOAD", None)
    env["ASAN_OPTIONS"] = "detect_leaks=1:abort_on_error=0"
    env["UBSAN_OPTIONS"] = "print_stacktrace=1:halt_on_error=1"
    if target.startswith("state_"):
        from srm_cosim.fmi.fmu import unpacked

        model = target.split("_", 1)[1]
        env["FUZZ_RESOURCES"] = (Path(unpacked(ROOT / "dist" / f"{model}.fmu")) / "resources").as_uri()
    return env


def write_seeds(target: str, folder: Path) -> int:
    """Seeds from the project's own writers into `folder`; returns how many."""
    folder.mkdir(parents=True, exist_ok=True)
    seeds: list[bytes] = []
    if target == "machine_data":
        small = WORK / "small_machine_data.txt"
        subprocess.run(
            [sys.executable, str(ROOT / "build_scripts" / "gen_machine_data.py"), "--grid", "coarse"]
            + ["--nx", "7", "--ni", "7", "--npsi", "7", "--nT", "7", "-o", str(small)],
            check=True,
        )
        text = small.read_text()
        sys.path.insert(0, str(ROOT / "tests"))
        from md_corruptions import corruptions

        seeds = [text.encode()] + [bad.encode() for _, bad, _ in corruptions(text)]
    else:
        seeds = states(target.split("_", 1)[1])
    for blob in seeds:
        (folder / hashlib.sha1(blob).hexdigest()).write_bytes(blob)
    return len(seeds)


def states(model: str) -> list[bytes]:
    """Serialized states of the shipped FMU: just instantiated, initialized, and after 50 and 400
    steps with the inputs of the thread test (tests/test_threads.py's PLANS)."""
    import numpy as np

    from srm_cosim.fmi.fmu import Fmu

    sys.path.insert(0, str(ROOT / "tests"))
    from test_threads import PLANS

    settings, inputs, _ = PLANS[model]
    fmu = ROOT / "dist" / f"{model}.fmu"
    out = []
    with Fmu(fmu) as raw:
        out.append(raw.serialize_state(raw.get_state()))
    params = {name: (int(v[1:]) if v[0] == "i" else float(v[1:])) for name, v in settings.items()}
    with Fmu(fmu) as run:
        run.initialize(params)
        rng = np.random.default_rng(3)
        for k in range(401):
            if k in (0, 50, 400):
                out.append(run.serialize_state(run.get_state()))
            values = {n: rng.uniform(*map(float, span.split(":"))) for n, span in inputs.items()}
            run.set_reals(list(values), list(values.values()))
            run.do_step(1e-4)
    return out


def fuzz(target: str, binary: Path, runs: int, max_time: int) -> Report:
    corpus = WORK / "corpus" / target
    artifacts = WORK / "artifacts" / target
    shutil.rmtree(artifacts, ignore_errors=True)
    artifacts.mkdir(parents=True)
    write_seeds(target, corpus)
    regression = REGRESSION / target
    regression.mkdir(parents=True, exist_ok=True)
    env = resources_env(target)
    cmd = [str(binary), f"-runs={runs}", f"-max_total_time={max_time}", f"-max_len={MAX_LEN}", "-timeout=10"]
    cmd += [
        "-rss_limit_mb=2048",
        "-print_final_stats=1",
        f"-artifact_prefix={artifacts}/",
        str(corpus),
        str(regression),
    ]
    print(f"fuzz: {target}: {' '.join(cmd[1:5])} ...", flush=True)
    started = time.monotonic()
    result = subprocess.run(cmd, capture_output=True, text=True, env=env)
    seconds = time.monotonic() - started
    log = result.stdout + result.stderr
    (WORK / f"{target}.log").write_text(log)
    findings = []
    # a unit slower than libFuzzer's report threshold (10 s) is written as slow-unit-*: a figure of
    # the machine's load as much as of the input, listed, not a finding (-timeout=10 makes a hang one)
    slow = sorted(p.name for p in artifacts.glob("slow-unit-*"))
    if slow:
        print(f"fuzz: {target}: {len(slow)} input(s) ran longer than 10 s once (machine load?): {', '.join(slow)}")
    for crash in sorted(p for p in artifacts.iterdir() if not p.name.startswith("slow-unit-")):
        minimised = artifacts / f"minimised-{crash.name}"
        subprocess.run(
            [str(binary), "-minimize_crash=1", "-runs=20000", f"-exact_artifact_path={minimised}", str(crash)],
            capture_output=True,
            env=env,
        )
        keep = minimised if minimised.is_file() else crash
        regression.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(keep, regression / f"{crash.name}.bin")  # raw bytes: the text lint skips .bin
        kept = regression.relative_to(ROOT) / f"{crash.name}.bin"
        findings.append(f"{crash.name} ({keep.stat().st_size} bytes, kept as {kept})")
    if result.returncode != 0 and not findings:
        findings.append(f"libFuzzer exited with {result.returncode} (see {WORK / (target + '.log')})")
    minimal = WORK / "min" / target
    shutil.rmtree(minimal, ignore_errors=True)
    minimal.mkdir(parents=True)
    subprocess.run(
        [str(binary), "-merge=1", f"-max_len={MAX_LEN}", str(minimal), str(corpus)], capture_output=True, env=env
    )

    def last(pattern: str, default: int = 0) -> int:
        found = re.findall(pattern, log)
        return int(found[-1]) if found else default

    done = last(r"stat::number_of_executed_units:\s+(\d+)")
    return Report(
        target,
        done,
        last(r"cov: (\d+)"),
        last(r"ft: (\d+)"),
        last(r"\((\d+) inline 8-bit counters\)"),
        len(list(minimal.iterdir())),
        seconds,
        findings,
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=1_000_000, help="executions per target (default 1,000,000)")
    parser.add_argument("--max-time", type=int, default=1800, help="a cap in seconds per target (default 1800)")
    parser.add_argument("--targets", default=",".join(TARGETS), help=f"comma-separated, of {', '.join(TARGETS)}")
    parser.add_argument("--no-install", action="store_true", help="skip, rather than apt-get install clang")
    args = parser.parse_args(argv)
    path = clang()
    if path is None:
        why = "clang with libFuzzer is not installed" if args.no_install else install_clang()
        path = clang()
        if path is None:
            print(f"fuzz: skipped: {why or 'clang -fsanitize=fuzzer does not link'}")
            return 0
    reports = []
    for target in args.targets.split(","):
        if target not in TARGETS:
            parser.error(f"unknown target {target} (known: {', '.join(TARGETS)})")
        reports.append(fuzz(target, build_libfuzzer(target, path), args.runs, args.max_time))
        print(reports[-1].line(), flush=True)
    print("\n".join(["fuzz: summary", *(r.line() for r in reports)]))
    return 1 if any(r.findings for r in reports) else 0


if __name__ == "__main__":
    sys.exit(main())
