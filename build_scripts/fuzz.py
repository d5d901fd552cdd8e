#!/usr/bin/env python3
"""Fuzzing the parsers and the FMI API: the machine-data loader (text and packed), the FMU-state
deserializer of each FMU, and each FMU's FMI 2.0 API driven by call sequences (api_<model>, tests/fuzz/fuzz_api.c), with
libFuzzer (clang) and ASan+UBSan (tests/fuzz/).

    python build_scripts/fuzz.py                 every target, >= 1,000,000 executions each (make fuzz)
    python build_scripts/fuzz.py --runs 20000    a shorter run
    python build_scripts/fuzz.py --targets machine_data

Each target's working corpus (build/fuzz/corpus/<target>/) starts from seeds written by the
project's own code (a small machine-data file from gen_machine_data.py and the corruptions of
tests/md_corruptions.py; FMU states serialized by the FMUs after real steps) and the regression
corpus tests/fuzz/regression/<target>/; an API target's seeds are call sequences written from the
reference cases' input tables (api_seeds: parameters, initialization, then per row the inputs and a
step, with state, replay and serialization checks between). A crash is minimised (libFuzzer -minimize_crash), copied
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
TARGETS = [
    "machine_data",
    "machine_data_packed",
    "state_SRMPlant",
    "state_DPTCController",
    "api_SRMPlant",
    "api_DPTCController",
]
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
    if target == "machine_data_packed":  # the harness includes machine_data.c (its checksum, byte order)
        return [FUZZ_DIR / "fuzz_machine_data_packed.c"], [ROOT / "fmu_src" / "machine"]
    model = target.split("_", 1)[1]
    staged = ROOT / "build" / "release" / model / "src"  # what build_fmu.py compiled into dist/<model>.fmu
    if not staged.is_dir():
        raise SystemExit(f"fuzz: {staged} is missing: build the FMUs first (make fmus)")
    harness = FUZZ_DIR / ("fuzz_api.c" if target.startswith("api_") else "fuzz_state.c")
    return [harness, *sorted(staged.glob("*.c"))], [staged]


def defines(target: str) -> list[str]:
    """The harness's own switches: the API target checks the plant's energy balance."""
    return ["-DFUZZ_PLANT"] if target == "api_SRMPlant" else []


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
        [*files, *extra],
        out,
        include=include,
        flags=[*flags, *defines(target)],
        libs=["-lm"],
        compiler=compiler,
        host=False,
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
    if target.startswith(("state_", "api_")):
        from srm_cosim.fmi.fmu import unpacked

        model = target.split("_", 1)[1]
        env["FUZZ_RESOURCES"] = (Path(unpacked(ROOT / "dist" / f"{model}.fmu")) / "resources").as_uri()
    if target.startswith("api_") or target == "machine_data_packed":
        env["FUZZ_MACHINE_DATA"] = str(small_machine_data())
    return env


def small_machine_data() -> Path:
    """A 7 x 7 machine-data file from gen_machine_data.py (5.3 kB; the shipped ones are 0.3 and 2.3 MB)."""
    small = WORK / "small_machine_data.txt"
    if not small.is_file():
        WORK.mkdir(parents=True, exist_ok=True)
        subprocess.run(
            [sys.executable, str(ROOT / "build_scripts" / "gen_machine_data.py"), "--grid", "coarse"]
            + ["--nx", "7", "--ni", "7", "--npsi", "7", "--nT", "7", "-o", str(small)],
            check=True,
            capture_output=True,
        )
    return small


def write_seeds(target: str, folder: Path) -> int:
    """Seeds from the project's own writers into `folder`; returns how many."""
    folder.mkdir(parents=True, exist_ok=True)
    seeds: list[bytes] = []
    if target == "machine_data":
        text = small_machine_data().read_text()
        sys.path.insert(0, str(ROOT / "tests"))
        from md_corruptions import corruptions

        seeds = [text.encode()] + [bad.encode() for _, bad, _ in corruptions(text)]
    elif target == "machine_data_packed":  # the packed form the build writes, whole and cut short
        packed = build_fmu.packed_machine_data(small_machine_data(), WORK).read_bytes()
        seeds = [packed, packed[: len(packed) // 2], packed[:300]]
    elif target.startswith("api_"):
        seeds = api_seeds(target.split("_", 1)[1])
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


# The operations of tests/fuzz/fuzz_api.c (run_operation's opcodes, op % 24) the seeds use.
OP_SET_REAL, OP_SET_INTEGER, OP_SET_BOOLEAN, OP_SETUP, OP_ENTER, OP_EXIT = 0, 3, 4, 6, 7, 8
OP_DO_STEP, OP_READ, OP_GET_STATE, OP_SET_STATE, OP_SERIALIZE, OP_REPLAY, OP_TERMINATE = 9, 13, 14, 15, 17, 18, 20
H_TS = 0  # decode_h's table[0]: 1e-4 s
SEED_STEPS = 40  # rows of each reference case per seed (the harness steps at most 10 ms per input)
INT_SPECIALS = [0, 1, -1, 2, 3, 4, 5, 10, 100, 10000, 10001, 2**31 - 1, -(2**31), 12, 16, 1024]  # decode_int's
# Each reference case is also written with the parameters of a drive on a test bench (converter losses
# and dead time, an R-C link, a sensor path; the controller's sampling chain and encoder), so the
# seeds reach the plant's converter and link code and the controller's sensors; and once with the
# harness's small machine data (FUZZ_MACHINE_DATA: the loader and other tables).
BENCH = {
    "SRMPlant": {"V_T0": "1.5", "r_T": "0.02", "V_F0": "1.2", "r_F": "0.015", "t_dead": "1e-6", "E_on": "1e-4"}
    | {"E_off": "1.5e-4", "E_rr": "5e-5", "R_dc": "0.5", "C_dc": "470e-6", "f_sense": "2e4", "load_mode": "1"},
    "DPTCController": {"i_gain": "1.01", "i_offset": "0.05", "i_noise_rms": "0.02", "adc_bits": "12"}
    | {"adc_range": "20", "encoder_counts": "1024", "speed_filter_tau": "2e-3", "noise_seed": "3"},
}
OP_SET_STRING, SMALL_MACHINE_DATA = 5, 1  # set_string's values[1]: FUZZ_MACHINE_DATA


def api_seeds(model: str) -> list[bytes]:
    """Call sequences from the reference cases of `model` (their *_in.csv
    and *_ref.opt): the case's start values, setup, enter and exit initialization, then for each of
    the first SEED_STEPS rows the inputs and a doStep of 1e-4 s and a read of every variable; a state
    is taken at row 5, restored at row 20, serialized at row 10 and replayed at row 30; the FMU
    terminated at the end; each case three times: as it is, with BENCH's parameters, and on the
    small machine data. Encoded as fuzz_api.c's run_operation decodes them."""
    import csv
    import struct
    import xml.etree.ElementTree as ET

    root = ET.parse(ROOT / "modelDescription" / f"{model}.xml").getroot()
    slots = {}  # name -> (type, slot)
    base = {"Real": 0, "Integer": 1000, "Boolean": 2000, "String": 3000}
    for var in root.iter("ScalarVariable"):
        kind = next(iter(var)).tag
        slots[var.get("name")] = (kind, int(var.get("valueReference")) - base[kind])

    def setting(name: str, value: str) -> bytes:
        kind, slot = slots[name]
        if kind == "Real":  # raw double (decode_real's mode 3)
            return bytes([OP_SET_REAL, slot, 3, 0]) + struct.pack("<d", float(value))
        number = int(value in ("true", "True", "1")) if kind == "Boolean" else int(float(value))
        op = OP_SET_BOOLEAN if kind == "Boolean" else OP_SET_INTEGER
        if number in INT_SPECIALS:  # decode_int's mode 2
            return bytes([op, slot, 2, INT_SPECIALS.index(number)])
        return bytes([op, slot, 3, number & 0xFF]) if -128 <= number <= 127 else b""

    def sequence(starts: bytes, names: list[str], rows: list[list[str]]) -> bytes:
        program = starts + bytes([OP_SETUP, 0, OP_ENTER, OP_EXIT, OP_READ])
        for k, row in enumerate(rows):
            program += b"".join(setting(n, v) for n, v in zip(names, row[1:]) if n in slots)
            program += bytes([OP_DO_STEP, 0, H_TS, OP_READ])
            program += {
                5: bytes([OP_GET_STATE, 0]),
                10: bytes([OP_SERIALIZE, 0, 0, 0]),
                20: bytes([OP_SET_STATE, 1]),
                30: bytes([OP_REPLAY, 3, H_TS, H_TS, H_TS, H_TS]),
            }.get(k, b"")
        return program + bytes([OP_TERMINATE, OP_READ])

    folder = ROOT / "python_harness" / "srm_cosim" / "traces" / "references" / model
    seeds = []
    for case in sorted(p for p in folder.iterdir() if p.is_dir()):
        starts = []
        for line in (case / f"{model}_ref.opt").read_text().splitlines():
            parts = [p.strip() for p in line.split(",")]
            if parts[0] == "StartValue" and parts[1] in slots:
                starts.append(setting(parts[1], parts[2]))
        with open(case / f"{model}_in.csv", newline="") as f:
            rows = list(csv.reader(f))
        names, rows = rows[0][1:], rows[1 : SEED_STEPS + 1]
        for extra in (
            b"",
            b"".join(setting(n, v) for n, v in BENCH[model].items()),
            bytes([OP_SET_STRING, 0, SMALL_MACHINE_DATA]),
        ):
            seeds.append(sequence(b"".join(starts) + extra, names, rows))
    return seeds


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
