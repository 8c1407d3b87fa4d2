#!/usr/bin/env python3
"""sdfray's benchmark table. Builds Release (through ./sdfray), builds the baselines beside it,
and measures each row against its baseline in the same run, alternating the programs so that
machine noise falls on both. Outputs are checked: a fast wrong image does not count.

Usage: bench/run.py [--runs N] [--only thesis|models|scaling|marching ...]
Prints a Markdown table (paste it into bench/README.md with the machine and the date).
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SHARED = os.path.join(os.path.dirname(ROOT), "shared")
BUILD = os.path.join(ROOT, "build")
BENCH_BUILD = os.path.join(BUILD, "bench")
SDFRAY = os.path.join(BUILD, "sdfray")


def sh(cmd, **kw):
    return subprocess.run(cmd, check=True, capture_output=True, text=True, **kw)


def timed(cmd):
    """Runs cmd under /usr/bin/time; returns (stdout, peak RSS in MiB)."""
    r = subprocess.run(["/usr/bin/time", "-f", "%M"] + cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"failed: {' '.join(cmd)}\n{r.stdout}{r.stderr}")
    rss_kib = int(r.stderr.strip().splitlines()[-1])
    return r.stdout, rss_kib / 1024.0


def read_ppm(path):
    with open(path, "rb") as f:
        data = f.read()
    parts = data.split(b"\n", 3)
    w, h = map(int, parts[1].split())
    return w, h, parts[3]


def compare(a, b):
    """(mean absolute difference in levels, share of pixels off by more than 2 levels)."""
    wa, ha, pa = read_ppm(a)
    wb, hb, pb = read_ppm(b)
    assert (wa, ha) == (wb, hb), "image sizes differ"
    total = 0
    off = 0
    for i in range(0, len(pa), 3):
        d0 = abs(pa[i] - pb[i]); d1 = abs(pa[i + 1] - pb[i + 1]); d2 = abs(pa[i + 2] - pb[i + 2])
        total += d0 + d1 + d2
        if max(d0, d1, d2) > 2:
            off += 1
    return total / len(pa), off / (wa * ha)


def build():
    sh([os.path.join(ROOT, "sdfray"), "--version"])
    os.makedirs(BENCH_BUILD, exist_ok=True)
    thesis = os.path.join(SHARED, "bench", "thesis")
    native = os.path.join(BENCH_BUILD, "native_thesis")
    glsl = os.path.join(BENCH_BUILD, "glsl_thesis")
    if not os.path.exists(native):
        sh(["c++", "-O3", "-march=native", "-std=c++20", "-pthread",
            os.path.join(thesis, "native_thesis.cpp"), "-o", native])
    if not os.path.exists(glsl):
        sh(["c++", "-O2", "-std=c++20", os.path.join(thesis, "glsl_thesis.cpp"), "-o", glsl,
            "-lEGL", "-lGLESv2"])
    return native, glsl


def sdfray_render(scene, out, args):
    stdout, rss = timed([SDFRAY, "render", scene, "-o", out, "--json", "--quiet"] + args)
    j = json.loads(stdout)
    return j["seconds"] * 1000.0, j, rss


def row_thesis(runs, tmp, native, glsl):
    thesis = os.path.join(SHARED, "bench", "thesis")
    scene = os.path.join(thesis, "thesis.sdfr")
    frag = os.path.join(thesis, "thesis.frag")
    t_sdf, t_cold, t_nat, t_glsl, t_sdf1 = [], [], [], [], []
    env = dict(os.environ, LP_NUM_THREADS="2")
    stats = rss = rss_nat = rss_glsl = None
    for _ in range(runs):
        # Five frames in one process, timed as the GLSL baseline times its draws: the median
        # after a first one (which compiles, as its first draw compiles the shader).
        ms, stats, rss = sdfray_render(scene, f"{tmp}/sdfray.ppm", ["--threads", "2", "--frames", "5"])
        t_cold.append(ms)
        t_sdf.append(stats["median_frame_seconds"] * 1000.0)
        _, j1, _ = sdfray_render(scene, f"{tmp}/sdfray1.ppm", ["--threads", "1", "--frames", "5"])
        t_sdf1.append(j1["median_frame_seconds"] * 1000.0)
        out, rss_nat = timed([native, "1280", "720", "2", f"{tmp}/native.ppm"])
        t_nat.append(float(out.split()[-1]))
        r = subprocess.run(["/usr/bin/time", "-f", "%M", glsl, frag, "1280", "720", "5", f"{tmp}/glsl.ppm"],
                           capture_output=True, text=True, env=env)
        if r.returncode != 0:
            sys.exit("glsl baseline failed:\n" + r.stderr)
        t_glsl.append(float(r.stdout.split()[-1]))
        rss_glsl = int(r.stderr.strip().splitlines()[-1]) / 1024.0
    mean_n, off_n = compare(f"{tmp}/sdfray.ppm", f"{tmp}/native.ppm")
    mean_g, off_g = compare(f"{tmp}/sdfray.ppm", f"{tmp}/glsl.ppm")
    ok = mean_n <= 0.05 and off_n <= 0.001 and mean_g <= 0.05 and off_g <= 0.001
    same_bytes = open(f"{tmp}/sdfray.ppm", "rb").read() == open(f"{tmp}/sdfray1.ppm", "rb").read()
    m_sdf, m_cold, m_nat, m_glsl, m_sdf1 = (statistics.median(x) for x in (t_sdf, t_cold, t_nat, t_glsl, t_sdf1))
    steps = f"{stats['mean_steps_primary']:.1f} / {stats['mean_steps_shadow']:.1f}"
    rows = [
        ("thesis 1280x720, sdfray, 2 threads (median frame after the first, as the GLSL draws)", f"{m_sdf:.0f}",
         steps, f"{rss:.0f}",
         f"image vs native: mean {mean_n:.4f}, >2: {100*off_n:.3f} %; vs GLSL: mean {mean_g:.4f}, >2: {100*off_g:.3f} %"
         + ("" if ok else "  **MISMATCH**")),
        ("thesis, sdfray, 2 threads, first frame (compiling the tape)", f"{m_cold:.0f}", steps, "",
         f"vs the scalar port {m_nat / m_cold:.2f}x, vs llvmpipe {m_glsl / m_cold:.2f}x"),
        ("thesis, scalar C++ port (native_thesis), 2 threads", f"{m_nat:.0f}", "", f"{rss_nat:.0f}",
         f"sdfray is {m_nat / m_sdf:.2f}x faster (target 6x)"),
        ("thesis, GLSL on llvmpipe, 2 threads (median of 5 draws after one)", f"{m_glsl:.0f}", "", f"{rss_glsl:.0f}",
         f"sdfray is {m_glsl / m_sdf:.2f}x faster (target 1x)"),
        ("thesis, sdfray, 1 thread (median frame after the first)", f"{m_sdf1:.0f}", steps, "",
         f"2 threads {m_sdf1 / m_sdf:.2f}x faster than 1 (target 1.8x); same bytes: {same_bytes}"),
    ]
    return rows


def gallery_scenes():
    out = []
    for sub in ("", "thesis", "artifacts"):
        d = os.path.join(ROOT, "examples", sub)
        out += sorted(os.path.join(d, f) for f in os.listdir(d) if f.endswith(".sdfr"))
    return out


MARCH_MODES = [
    ("sphere, k = 1", ["--set", "march=sphere", "--set", "relaxation=1"]),
    ("overrelaxed, k = 1", ["--set", "march=overrelaxed", "--set", "relaxation=1"]),
    ("sphere, auto", ["--set", "march=sphere", "--set", "relaxation=auto"]),
]


def row_marching(runs, tmp):
    """Steps per ray and time of the three marching modes on every 3D gallery scene at 640x360,
    each image compared with a reference traced with a small fixed step (k = 0.25, 4,000 steps)."""
    rows = []
    size = ["--width", "640", "--height", "360", "--threads", "2"]
    for scene in gallery_scenes():
        name = os.path.relpath(scene, os.path.join(ROOT, "examples"))
        _, j, _ = sdfray_render(scene, f"{tmp}/probe.ppm", ["--width", "8", "--height", "8"])
        if j["dim"] != 3:
            continue
        sdfray_render(scene, f"{tmp}/ref.ppm", size + ["--set", "relaxation=0.25", "--set", "max_steps=4000"])
        for mode, extra in MARCH_MODES:
            times = []
            for _ in range(runs):
                ms, j, rss = sdfray_render(scene, f"{tmp}/m.ppm", size + extra)
                times.append(ms)
            mean, off = compare(f"{tmp}/m.ppm", f"{tmp}/ref.ppm")
            rows.append((f"{name}, {mode}", f"{statistics.median(times):.0f}",
                         f"{j['mean_steps_primary']:.1f} / {j['mean_steps_shadow']:.1f}", f"{rss:.0f}",
                         f"k = {j['relaxation']:.3g}; vs fine reference: mean {mean:.3f}, >2: {100*off:.2f} %"))
    return rows


def count_black(path):
    w, h, px = read_ppm(path)
    return sum(1 for i in range(0, len(px), 3) if px[i] == 0 and px[i + 1] == 0 and px[i + 2] == 0)


def row_models(runs, tmp):
    """prospero.vm (2D sign picture, pruned by default) and molecule.json (3D, pruning forced on
    with --prune), each against --no-prune in the same run, images compared byte for byte."""
    rows = []
    models = os.path.join(SHARED, "bench-models")
    pros = os.path.join(models, "prospero.vm")
    t_p, t_n, t_first = [], [], []
    for _ in range(runs):
        # Time per frame after loading: the median of frames after the first, in one process.
        ms, jp, rss_p = sdfray_render(pros, f"{tmp}/p.ppm", ["--width", "1024", "--height", "1024", "--threads", "2",
                                                          "--frames", "21"])
        t_first.append(ms)
        t_p.append(jp["median_frame_seconds"] * 1000.0)
        ms, jn, rss_n = sdfray_render(pros, f"{tmp}/pn.ppm", ["--width", "1024", "--height", "1024", "--threads", "2",
                                                           "--no-prune"])
        t_n.append(ms)
    same = open(f"{tmp}/p.ppm", "rb").read() == open(f"{tmp}/pn.ppm", "rb").read()
    inside = count_black(f"{tmp}/p.ppm")
    mp, mn = statistics.median(t_p), statistics.median(t_n)
    build = jp["prune"]["build_seconds"] * 1000.0
    rows.append(("prospero.vm 1024x1024 sign, pruned, 2 threads (median frame after the first)", f"{mp:.1f}", "1 / -",
                 f"{rss_p:.0f}",
                 f"{inside} inside pixels (expected 132816){'' if inside == 132816 else ' **MISMATCH**'}; "
                 f"first frame {statistics.median(t_first):.1f} ms; the runs' medians {min(t_p):.1f} to {max(t_p):.1f} ms; "
                 f"{jp['prune']['cells']} tiles on intervals ({jp['prune'].get('decided', 0)} decided), "
                 f"{build:.0f} ms of intervals per thread, {jp['mean_tape_per_eval']:.1f} instructions per evaluation "
                 f"(tape {jp['tape_size']}); target 5 ms"))
    rows.append(("prospero.vm, --no-prune", f"{mn:.0f}", "1 / -", f"{rss_n:.0f}",
                 f"the pruned first frame is {mn / statistics.median(t_first):.2f}x faster; same bytes: {same}"))
    mol = os.path.join(models, "molecule.json")
    t_p, t_n = [], []
    for _ in range(runs):
        ms, jp, rss_p = sdfray_render(mol, f"{tmp}/m.ppm", ["--width", "1280", "--height", "720", "--threads", "2",
                                                          "--prune"])
        t_p.append(ms)
        ms, jn, rss_n = sdfray_render(mol, f"{tmp}/mn.ppm", ["--width", "1280", "--height", "720", "--threads", "2",
                                                           "--no-prune"])
        t_n.append(ms)
    same = open(f"{tmp}/m.ppm", "rb").read() == open(f"{tmp}/mn.ppm", "rb").read()
    mp, mn = statistics.median(t_p), statistics.median(t_n)
    # Rays cross the index's empty cells in one jump each, so they reach the surface at other
    # points within epsilon of it than plain steps do: the images are compared, not the bytes.
    mean_m, off_m = compare(f"{tmp}/m.ppm", f"{tmp}/mn.ppm")
    steps_p = f"{jp['mean_steps_primary']:.1f} / {jp['mean_steps_shadow']:.1f}"
    steps_n = f"{jn['mean_steps_primary']:.1f} / {jn['mean_steps_shadow']:.1f}"
    hits = f"hits {100 * jp['reasons']['hit']:.2f} % vs {100 * jn['reasons']['hit']:.2f} %"
    rows.append(("molecule.json 1280x720, --prune, 2 threads", f"{mp:.0f}", steps_p, f"{rss_p:.0f}",
                 f"index built in {jp['prune']['build_seconds'] * 1000:.0f} ms, {jp['mean_tape_per_eval']:.0f} "
                 f"instructions per evaluation (tape {jp['tape_size']}); image vs --no-prune: mean {mean_m:.4f}, "
                 f">2: {100 * off_m:.2f} %, {hits}; same bytes: {same}"))
    rows.append(("molecule.json, --no-prune", f"{mn:.0f}", steps_n, f"{rss_n:.0f}",
                 f"--prune is {mn / mp:.2f}x faster (target 50x)"))
    return rows


def row_scaling(runs, tmp):
    """N random spheres (a seeded generator, radius 0.02-0.06 in [-1, 1]^3) at 640x360."""
    import random
    rows = []
    times = {}
    for n in (10, 100, 1000, 10000):
        rng = random.Random(n)
        path = f"{tmp}/spheres{n}.sdfr"
        with open(path, "w") as f:
            f.write("render { width: 640, height: 360 }\n"
                    "camera { eye: [0, 1.5, -3.5], target: [0, 0, 0], fov: 45deg }\nscene = ")
            f.write("\n  | ".join(
                f"sphere({rng.uniform(0.02, 0.06):.4f}).translate([{rng.uniform(-1, 1):.4f}, {rng.uniform(-1, 1):.4f}, "
                f"{rng.uniform(-1, 1):.4f}])" for _ in range(n)))
            f.write(";\n")
        for mode in (["--prune"], ["--no-prune"]):
            ts = []
            for _ in range(runs):
                ms, j, rss = sdfray_render(path, f"{tmp}/s.ppm", ["--threads", "2", "--quiet"] + mode)
                ts.append(ms)
            times[(n, mode[0])] = statistics.median(ts)
            rows.append((f"{n} spheres 640x360, {mode[0]}", f"{times[(n, mode[0])]:.0f}",
                         f"{j['mean_steps_primary']:.1f} / {j['mean_steps_shadow']:.1f}", f"{rss:.0f}",
                         f"tape {j['tape_size']}, {j['mean_tape_per_eval']:.0f} instructions per evaluation"))
    for mode in ("--prune", "--no-prune"):
        rows.append((f"scaling {mode}", "", "", "",
                     f"10,000 spheres take {times[(10000, mode)] / times[(100, mode)]:.1f}x the time of 100 (target 5x)"))
    return rows


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--only", choices=["thesis", "marching", "models", "scaling"], action="append",
                    help="run only these tables (default: all)")
    args = ap.parse_args()
    if not os.path.isdir(SHARED):
        sys.exit(f"the benchmark inputs are missing: {SHARED}")
    native, glsl = build()
    only = set(args.only or ["thesis", "models", "scaling", "marching"])
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        if "thesis" in only:
            rows += row_thesis(args.runs, tmp, native, glsl)
        if "models" in only:
            rows += row_models(args.runs, tmp)
        if "scaling" in only:
            rows += row_scaling(args.runs, tmp)
        if "marching" in only:
            rows += row_marching(args.runs, tmp)
    print("| workload | median ms | steps per ray (primary / shadow) | peak RSS MiB | check and ratio |")
    print("|---|---:|---:|---:|---|")
    for r in rows:
        print("| " + " | ".join(r) + " |")


if __name__ == "__main__":
    main()
