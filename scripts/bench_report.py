#!/usr/bin/env python3
"""Writes the generated part of benchmarks/README.md from Google Benchmark JSON files.

Usage: bench_report.py OUT_README BUILD_DIR JSON... [--default-build DIR RATIOS_JSON...]

Each JSON is one benchmark binary's `--benchmark_out` (repetitions with aggregates, run in random
interleaved order). The table lists, per benchmark, the median CPU time and the median of every
counter. A second table lists the ratios of medians (speedup_* and the like) that bench_common.hpp
wrote to ratios/<binary>.json beside the JSON: the ratio of the median thread-CPU times of the two
keys over all repetitions of one run of one binary, which is what counts on a shared, noisy machine.
The ratio files also carry the rows of the per-kernel tables (bench_common.hpp table_row()): one
table per kernel family (CLUT, HS, depth), a row per kernel (scalar, SSE2, AVX2, AVX-512, and the
library's own entry running the run-time choice) and a column per case (hot, cold, real frames), each
cell the OpenCV formulation's median time over ours. With --default-build, the rows of that build's
ratio files (the `bench-default` preset: a distribution's -O2, no -march) are added to each table,
the library's and every kernel below AVX-512 (with -march=native the compiler may give those AVX-512
encodings; at -O2 they are what an AVX2- or SSE-only CPU runs), so both builds show side by side. The header names the machine, its SIMD flags from
/proc/cpuinfo, the date, the compilers' flags and the cache and ring sizes of the cold cases.
Everything between the markers `<!-- generated:begin -->` and `<!-- generated:end -->` is replaced;
the rest of the README (the hand-written analysis) is kept.
"""
import datetime
import json
import os
import platform
import re
import subprocess
import sys

BEGIN = "<!-- generated:begin -->"
END = "<!-- generated:end -->"


def sh(cmd):
    try:
        return subprocess.run(cmd, shell=True, capture_output=True, text=True, timeout=30).stdout.strip()
    except Exception:  # noqa: BLE001 - best-effort machine facts
        return ""


def cache_value(build_dir, key):
    try:
        with open(os.path.join(build_dir, "CMakeCache.txt"), encoding="utf-8") as f:
            for line in f:
                if line.startswith(key + ":"):
                    return line.split("=", 1)[1].strip()
    except OSError:
        pass
    return ""


def fmt_time(ns):
    if ns >= 1e6:
        return f"{ns / 1e6:.3g} ms"
    if ns >= 1e3:
        return f"{ns / 1e3:.3g} us"
    return f"{ns:.3g} ns"


def fmt_counter(name, v):
    if name.startswith("speedup") or name.startswith("ratio"):
        return f"{name} {v:.2f}x"
    if abs(v) >= 1e9:
        return f"{name} {v / 1e9:.3g}G"
    if abs(v) >= 1e6:
        return f"{name} {v / 1e6:.3g}M"
    if abs(v) >= 100:
        return f"{name} {v:.0f}"
    return f"{name} {v:.3g}"


SIMD_FLAG = re.compile(r"^(sse\S*|ssse3|avx\S*|fma|f16c|bmi\d|popcnt|gfni|vaes|vpclmulqdq|amx\S*)$")


def cpu_flags():
    """The SIMD-related flags of the first CPU in /proc/cpuinfo, in its order."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("flags"):
                    return " ".join(x for x in line.split(":", 1)[1].split() if SIMD_FLAG.match(x))
    except OSError:
        pass
    return "?"


FAMILY_TITLES = {"Clut": "CLUT segmentation + centre of mass vs the OpenCV LUT form",
                 "Hs": "HS histogram vs cvtColor + calcHist (+ normalize; the library rows also "
                       "intersect, vs compareHist), fully masked",
                 "Depth": "packed depth decode + player statistics vs the OpenCV form"}
KERNEL_ORDER = ["Scalar", "Sse2", "Sse41", "Avx2", "Avx512Bw", "Avx512Vnni", "Avx512Vbmi"]


def kernel_tables(rows_by_build):
    """Markdown, one table per family: rows_by_build is [(build label, [table rows])]."""
    out = []
    families = []
    for _, rows in rows_by_build:
        for r in rows:
            if r["family"] not in families:
                families.append(r["family"])
    for fam in families:
        cases, cells, row_names = [], {}, []
        for label, rows in rows_by_build:
            for r in rows:
                if r["family"] != fam:
                    continue
                name = r["kernel"] if not label else f"{label}: {r['kernel']}"
                if name not in row_names:
                    row_names.append(name)
                if r["case"] not in cases:
                    cases.append(r["case"])
                cells[(name, r["case"])] = (f"{r['speedup']:.2f}x ({fmt_time(r['ours_ns'])} vs "
                                            f"{fmt_time(r['baseline_ns'])})")

        def order(name):
            base = name.split(": ", 1)[-1]
            lib = base.startswith("library")
            other_build = ": " in name
            k = KERNEL_ORDER.index(base.split(",")[0]) if base.split(",")[0] in KERNEL_ORDER else 99
            return (other_build, lib, k, name)

        row_names.sort(key=order)
        # Columns: the small region before the frame, hot before cold, real frames last.
        cases.sort(key=lambda c: ("vtest" in c, "frame" in c, "cold" in c, c))
        head = "| kernel | " + " | ".join(cases) + " |\n|---|" + "---:|" * len(cases) + "\n"
        body = "\n".join("| " + n + " | " + " | ".join(cells.get((n, c), "-") for c in cases) + " |"
                         for n in row_names)
        out.append(f"### {fam}: {FAMILY_TITLES.get(fam, fam)}\n\nEach cell: OpenCV's median time / "
                   f"ours (ours vs OpenCV's).\n\n{head}{body}\n")
    return "\n".join(out)


def to_ns(value, unit):
    return value * {"ns": 1.0, "us": 1e3, "ms": 1e6, "s": 1e9}.get(unit, 1.0)


def main():
    if len(sys.argv) < 4:
        print(__doc__)
        return 2
    out_path, build_dir, files = sys.argv[1], sys.argv[2], sys.argv[3:]
    default_dir, default_files = None, []
    if "--default-build" in files:
        i = files.index("--default-build")
        default_dir, default_files = files[i + 1], files[i + 2:]
        files = files[:i]
    sections = []
    table_rows = []
    memory = ""
    context = None
    kernels = ""
    repetitions = set()
    skip = {"name", "run_name", "run_type", "repetitions", "repetition_index", "threads", "iterations",
            "real_time", "cpu_time", "time_unit", "aggregate_name", "aggregate_unit", "family_index",
            "per_family_instance_index", "error_occurred", "error_message"}
    for path in files:
        with open(path, encoding="utf-8") as f:
            data = json.load(f)
        context = context or data.get("context", {})
        rows = []
        # Registration order (random interleaving reports the runs in the order they ran).
        benchmarks = sorted(data.get("benchmarks", []),
                            key=lambda b: (b.get("family_index", 0), b.get("per_family_instance_index", 0)))
        for b in benchmarks:
            if b.get("run_type") != "aggregate" or b.get("aggregate_name") != "median":
                continue
            repetitions.add(b.get("repetitions", 0))
            name = b.get("run_name", b["name"])
            counters = [fmt_counter(k, v) for k, v in b.items()
                        if k not in skip and isinstance(v, (int, float)) and not isinstance(v, bool)]
            rows.append(f"| `{name}` | {fmt_time(to_ns(b['cpu_time'], b.get('time_unit', 'ns')))} | "
                        f"{', '.join(counters)} |")
        title = os.path.basename(path).removesuffix(".json")
        section = (f"### {title}\n\n| benchmark | median CPU time | medians of the counters |\n"
                   f"|---|---:|---|\n" + "\n".join(rows) + "\n")
        ratios_path = os.path.join(os.path.dirname(path), "ratios", os.path.basename(path))
        if os.path.exists(ratios_path):
            with open(ratios_path, encoding="utf-8") as f:
                ratios = json.load(f)
            kernels = kernels or ratios.get("kernels", "")
            memory = memory or ratios.get("memory", "")
            table_rows += ratios.get("table", [])
            lines = [f"| {r['counter']} | `{r['numerator']}` / `{r['denominator']}` | "
                     f"{r['ratio']:.3g} | {fmt_time(r['numerator_ns'])} / {fmt_time(r['denominator_ns'])} | "
                     f"{r['runs']} |" for r in ratios.get("ratios", [])]
            if lines:
                section += ("\n| ratio | keys | ratio of medians | medians | runs |\n|---|---|---:|---|---:|\n"
                            + "\n".join(lines) + "\n")
        sections.append(section)

    cpu = sh("lscpu | sed -n 's/^Model name: *//p'") or platform.processor()
    flags = " ".join(x for x in [cache_value(build_dir, "CMAKE_BUILD_TYPE"),
                                 cache_value(build_dir, "CMAKE_CXX_FLAGS")] if x)
    compiler = sh("c++ --version | head -1")
    opencv = sh("pkg-config --modversion opencv4")
    mhz = (context or {}).get("mhz_per_cpu", "?")
    kernels = kernels or (context or {}).get("pfollow_kernels", "")
    reps = "/".join(str(r) for r in sorted(repetitions)) or "?"
    header = (f"Generated by `scripts/bench.sh` on {datetime.date.today().isoformat()}: {cpu}, "
              f"{os.cpu_count()} cores at {mhz} MHz (shared), {platform.system()} {platform.release()}, "
              f"{compiler}, OpenCV {opencv} (single-threaded: `cv::setNumThreads(1)`), build: {flags}"
              f"{'; pfollow kernels: ' + kernels if kernels else ''}. "
              f"{reps} repetitions of each benchmark in random interleaved order; medians. Ratios are "
              f"ratios of the medians of one run of one binary, which is what counts on a shared, noisy "
              f"machine.\n")
    rows_by_build = [("", table_rows)]
    default_note = ""
    if default_dir:
        drows, dkernels = [], ""
        for path in default_files:
            try:
                with open(path, encoding="utf-8") as f:
                    d = json.load(f)
            except (OSError, ValueError):
                continue
            dkernels = dkernels or d.get("kernels", "")
            drows += [r for r in d.get("table", []) if not r["kernel"].startswith("Avx512")]
        dflags = " ".join(x for x in [cache_value(default_dir, "CMAKE_BUILD_TYPE"),
                                      cache_value(default_dir, "CMAKE_CXX_FLAGS_RELEASE"),
                                      cache_value(default_dir, "CMAKE_CXX_FLAGS")] if x)
        rows_by_build.append(("-O2 build", drows))
        default_note = (f" Rows `-O2 build` come from a second run right after, of the `bench-default` "
                        f"preset ({dflags}; kernels: {dkernels}).")
    kernel_header = (f"## Per-kernel tables\n\n{datetime.date.today().isoformat()}, {cpu}, "
                     f"{os.cpu_count()} cores (shared); SIMD flags in /proc/cpuinfo: {cpu_flags()}. "
                     f"Build: {flags}; {memory}. Hot: the same pixels every iteration; cold: the "
                     f"next slot of a ring of copies larger than the last-level cache each "
                     f"iteration; vtest.avi: 16 real frames in turn.{default_note}\n\n")
    tables = kernel_tables(rows_by_build) if table_rows else ""
    failed = os.environ.get("PFOLLOW_BENCH_FAILED", "").split()
    if failed:
        header += (f"\n**Failed in this run, not in the tables:** {', '.join(failed)} (see the "
                   f"script's output: an agreement check between pfollow and OpenCV, or a "
                   f"benchmark, failed).\n")
    generated = (BEGIN + "\n" + header + "\n" + (kernel_header + tables + "\n## All benchmarks\n\n"
                                                   if tables else "")
                 + "\n".join(sections) + END)

    text = ""
    if os.path.exists(out_path):
        with open(out_path, encoding="utf-8") as f:
            text = f.read()
    if BEGIN in text and END in text:
        text = re.sub(re.escape(BEGIN) + ".*?" + re.escape(END), lambda _: generated, text, flags=re.S)
    else:
        text = ("# pfollow benchmarks\n\nRun `bash scripts/bench.sh`; it rewrites the generated part "
                "below.\n\n" + generated + "\n" + text)
    with open(out_path, "w", encoding="utf-8") as f:
        f.write(text)
    print(f"bench_report: wrote {out_path} ({len(sections)} binaries)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
