#!/usr/bin/env python3
"""Where a page's frames go while the workbench trains in the browser.

Reads the Chromium performance traces that `CRISP_WEB_TRACE=1 node web/test/browser.mjs`
writes (dist/web-trace-<task>.json, the training part of the test) and prints, per trace:
- the renderer's main thread (the page's JavaScript and wasm): how busy it was, its longest
  tasks, and how many ran over 50 ms (what freezes a page: no input is handled inside one);
- the frames (`BeginMainFrame`: eframe's frame, the app's logic, ui and painting, and the
  test's own animation-frame clock), and the time from one frame's start to the next;
- the GPU process's main thread: the compositor's buffer swaps (`SwapBuffers`), where a
  software GL (SwiftShader) draws the page's pixels, and which bound the gap between frames.

    python3 scripts/web_trace_report.py dist/web-trace-maze.json dist/web-trace-pick.json
"""

import json
import sys


def load(path):
    try:
        with open(path) as f:
            data = json.load(f)
    except (OSError, json.JSONDecodeError) as e:
        sys.exit(f"{path}: not a readable Chromium trace ({e})")
    events = data["traceEvents"] if isinstance(data, dict) else data
    threads = {(e["pid"], e["tid"]): e["args"]["name"] for e in events if e.get("ph") == "M" and e.get("name") == "thread_name"}
    return events, threads


def complete(events, thread, name=None):
    """The complete ('X') events of `thread`, of one name if given, by start time."""
    xs = [e for e in events if (e.get("pid"), e.get("tid")) == thread and e.get("ph") == "X" and (name is None or e["name"] == name)]
    return sorted(xs, key=lambda e: e["ts"])


def stats(durations_ms):
    d = sorted(durations_ms)
    if not d:
        return "none"
    return f"n {len(d)}, median {d[len(d) // 2]:.1f} ms, longest {d[-1]:.1f} ms"


def report(path):
    events, threads = load(path)
    by_name = {}
    for key, name in threads.items():
        by_name.setdefault(name, []).append(key)
    main = by_name.get("CrRendererMain", [None])[0]
    gpu = by_name.get("CrGpuMain", [None])[0]
    if main is None:
        sys.exit(f"{path}: no renderer main thread in the trace")
    tasks = complete(events, main, "RunTask")
    # A document's teardown (`LayerTreeHost::~LayerTreeHost`, the page navigated away from)
    # runs on the same thread; it is the browser's, not the page's, and is left out.
    teardowns = complete(events, main, "LayerTreeHost::~LayerTreeHost")
    teardown = {id(t) for t in tasks for e in teardowns if t["ts"] <= e["ts"] < t["ts"] + t["dur"]}
    tasks = [t for t in tasks if id(t) not in teardown]
    span = (tasks[-1]["ts"] + tasks[-1]["dur"] - tasks[0]["ts"]) / 1e3 if tasks else 0.0
    busy = sum(t["dur"] for t in tasks) / 1e3
    durations = [t["dur"] / 1e3 for t in tasks]
    print(path)
    print(f"  renderer main thread: {span:.0f} ms traced, {100 * busy / max(span, 1e-9):.0f} % busy; tasks {stats(durations)}; over 50 ms: {sum(d > 50 for d in durations)}")
    # A frame on the main thread: its animation-frame callbacks (eframe's frame and the test's
    # clock) and the page's layout and paint, in one `BeginMainFrame` task.
    frames = complete(events, main, "ProxyMain::BeginMainFrame")
    print(f"  frames on the main thread: {stats([f['dur'] / 1e3 for f in frames])}")
    starts = [f["ts"] for f in frames]
    gaps = [(b - a) / 1e3 for a, b in zip(starts, starts[1:])]
    print(f"  from one frame's start to the next: {stats(gaps)}")
    if gpu is not None:
        swaps = complete(events, gpu, "SkiaOutputSurfaceImplOnGpu::SwapBuffers")
        gpu_tasks = complete(events, gpu, "RunTask")
        gpu_busy = sum(t["dur"] for t in gpu_tasks) / 1e3
        print(f"  GPU process main thread: {100 * gpu_busy / max(span, 1e-9):.0f} % busy; buffer swaps {stats([s['dur'] / 1e3 for s in swaps])}")


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    for p in sys.argv[1:]:
        report(p)
