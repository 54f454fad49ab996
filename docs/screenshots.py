"""Screenshots of kite_exudyn recordings in the real rerun viewer, under a virtual X display.

    python docs/screenshots.py --flight logs/<sim-run>/recording.rrd --plan logs/<plan-run>/recording.rrd \
        --validation logs/<validate-run>/recording.rrd [--out docs/screenshots] [--times 4 20]

For each recording: start the viewer that ships in the ``rerun-sdk`` wheel (the ``rerun`` next to
this Python) on its stored default blueprint, wait until the file has loaded, move the time cursor
to a fixed time through the viewer's control API (``rerun.experimental.ViewerClient``), pause, wait
for the software renderer, and save the viewer's own rendering of the whole window as a PNG
(1920x1080). A view that reports a visualisation error is printed. Written files:

- ``flight_t<T>s.png`` for each ``--times`` (simulated seconds) of the flight recording;
- ``plan.png`` (timeline ``plan_time`` at ``--plan-time``, the *plan* tab: the default layout) and
  ``plan_convergence.png`` (timeline ``iteration`` at the last iteration, the *convergence* tab);
- ``validation.png``.

It installs nothing. It needs, on PATH: ``Xvfb`` (package xvfb), Mesa's software Vulkan driver
(mesa-vulkan-drivers), and ``convert`` from ImageMagick to shrink the PNGs (optional)::

    apt-get install -y xvfb mesa-vulkan-drivers imagemagick xdotool

Make the recordings with ``kite-exudyn optimize -o traj.json --logs L``, ``kite-exudyn simulate
--trajectory traj.json --logs L`` and ``kite-exudyn validate --logs L``. The viewer and Xvfb are
started with their own temporary home (no analytics, no saved viewer state) and stopped by PID.
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

WIDTH, HEIGHT = 1920, 1080
LOAD_TIMEOUT_S = 120.0


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _free_display() -> int:
    for n in range(90, 200):
        if not Path(f"/tmp/.X{n}-lock").exists() and not Path(f"/tmp/.X11-unix/X{n}").exists():
            return n
    raise RuntimeError("no free X display number in :90-:199")


def _stop(proc: subprocess.Popen | None) -> None:
    """Stop a process we started (its own process group), then reap it."""
    if proc is None or proc.poll() is not None:
        return
    try:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=10)
    except (ProcessLookupError, subprocess.TimeoutExpired):
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.wait(timeout=10)


class Display:
    """An Xvfb display :n at WIDTHxHEIGHT with the Composite extension (without it captures are black)."""

    def __init__(self, home: Path):
        if shutil.which("Xvfb") is None:
            sys.exit("screenshots: Xvfb not found (apt-get install -y xvfb mesa-vulkan-drivers imagemagick)")
        self.number = _free_display()
        self.proc = subprocess.Popen(["Xvfb", f":{self.number}", "-screen", "0", f"{WIDTH}x{HEIGHT}x24",
                                      "-extension", "Composite", "-nolisten", "tcp"],
                                     stdout=open(home / "xvfb.log", "w"), stderr=subprocess.STDOUT,
                                     start_new_session=True)
        for _ in range(100):
            if Path(f"/tmp/.X11-unix/X{self.number}").exists():
                break
            time.sleep(0.1)
        else:
            self.close()
            sys.exit("screenshots: Xvfb did not start (see its log)")

    def close(self) -> None:
        _stop(self.proc)


class Viewer:
    """The wheel's rerun viewer on one recording, driven through its control API."""

    def __init__(self, rrd: Path, display: Display, home: Path):
        from rerun.experimental import ViewerClient
        exe = Path(sys.executable).with_name("rerun")
        if not exe.exists():
            exe = Path(shutil.which("rerun") or "rerun")
        env = dict(os.environ, DISPLAY=f":{display.number}", WGPU_BACKEND="vulkan", RERUN_ANALYTICS="0",
                   HOME=str(home), XDG_DATA_HOME=str(home / "data"), XDG_CONFIG_HOME=str(home / "config"),
                   XDG_CACHE_HOME=str(home / "cache"))
        port = _free_port()
        self.proc = subprocess.Popen([str(exe), "--port", str(port), "--window-size", f"{WIDTH}x{HEIGHT}",
                                      "--hide-welcome-screen", "--memory-limit", "4GB", str(rrd)],
                                     env=env, stdout=open(home / f"viewer-{rrd.parent.name}.log", "w"),
                                     stderr=subprocess.STDOUT, start_new_session=True)
        t0 = time.monotonic()
        while True:
            if self.proc.poll() is not None:
                sys.exit(f"screenshots: the viewer exited with status {self.proc.returncode} (see {home})")
            try:
                self.client = ViewerClient.connect(f"rerun+http://127.0.0.1:{port}/proxy")
                state = self.client.get_state()
                if not state.loading and state.recordings and state.recordings[0].timelines:
                    break
            except Exception:  # not listening yet
                pass
            if time.monotonic() - t0 > LOAD_TIMEOUT_S:
                self.close()
                sys.exit(f"screenshots: {rrd} did not load within {LOAD_TIMEOUT_S:.0f} s")
            time.sleep(1.0)
        self.state = state
        self.display = display

    def timeline(self, name: str):
        for tl in self.state.recordings[0].timelines:
            if tl.name == name:
                return tl
        raise SystemExit(f"screenshots: the recording has no timeline {name!r}")

    def select_tab(self, index: int) -> None:
        """Show tab ``index`` of the layout's tab container (as a click on its title would)."""
        bp = self.client.get_blueprint().blueprint
        for part in bp.values():
            c = part.get("ContainerBlueprint", {})
            if c.get("container_kind") == "Tabs":
                c["active_tab"] = c["contents"][index]
                self.client.set_blueprint(bp, of="recording")
                return
        raise SystemExit("screenshots: the layout has no tabs")

    def _park_pointer(self) -> None:
        """Move the X pointer onto the empty top bar: where it was, the viewer draws a hover tooltip into the shot."""
        exe = shutil.which("xdotool")
        if exe:
            subprocess.run([exe, "mousemove", str(WIDTH // 3), "8"], env=dict(os.environ, DISPLAY=f":{self.display.number}"),
                           capture_output=True, timeout=10)

    def shot(self, path: Path, settle_s: float = 6.0) -> Path:
        self._park_pointer()
        time.sleep(settle_s)              # the software renderer needs a few frames
        png = self.client.take_screenshot()
        path.write_bytes(png)
        for view in self.client.get_state().views:
            for r in view.reports:
                print(f"  view {view.name!r}: {r}", file=sys.stderr)
        _shrink(path)
        print(f"wrote {path} ({path.stat().st_size / 1e3:.0f} kB)")
        return path

    def close(self) -> None:
        _stop(self.proc)


def _shrink(path: Path) -> None:
    """Re-encode as an 8-bit palette PNG (about a third of the size) when ImageMagick is there."""
    exe = shutil.which("convert")
    if exe is None:
        return
    tmp = path.with_suffix(".tmp.png")
    r = subprocess.run([exe, str(path), "-strip", "-colors", "256", "-define", "png:compression-level=9",
                        f"PNG8:{tmp}"], capture_output=True)
    if r.returncode == 0 and tmp.exists():
        tmp.replace(path)
    elif tmp.exists():
        tmp.unlink()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--flight", type=Path, help="recording.rrd of a simulate run")
    ap.add_argument("--plan", type=Path, help="recording.rrd of an optimize run")
    ap.add_argument("--validation", type=Path, help="recording.rrd of a validate run")
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "screenshots")
    ap.add_argument("--times", type=float, nargs="+", default=[4.0, 24.0],
                    help="simulated times [s] of the flight screenshots (default 4 24)")
    ap.add_argument("--plan-time", type=float, default=12.0, help="plan_time cursor [s] of plan.png (default 12)")
    args = ap.parse_args(argv)
    if not (args.flight or args.plan or args.validation):
        ap.error("give at least one of --flight, --plan, --validation")
    for p in (args.flight, args.plan, args.validation):
        if p is not None and not p.is_file():
            ap.error(f"{p}: no such recording")
    args.out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="kite-screens-") as tmp:
        home = Path(tmp)
        display = Display(home)
        try:
            if args.flight:
                v = Viewer(args.flight, display, home)
                try:
                    for t in args.times:
                        v.client.set_time("sim_time", duration=float(t), play_state="paused")
                        v.shot(args.out / f"flight_t{t:g}s.png")
                finally:
                    v.close()
            if args.plan:
                v = Viewer(args.plan, display, home)
                try:
                    v.client.set_time("plan_time", duration=args.plan_time, play_state="paused")
                    v.shot(args.out / "plan.png")
                finally:
                    v.close()
                v = Viewer(args.plan, display, home)
                try:                      # what a user sees after picking the iteration timeline and tab
                    v.select_tab(1)
                    last = v.timeline("iteration").end
                    v.client.set_time("iteration", sequence=int(last), play_state="paused")
                    v.shot(args.out / "plan_convergence.png")
                finally:
                    v.close()
            if args.validation:
                v = Viewer(args.validation, display, home)
                try:
                    tl = v.timeline("sim_time")
                    v.client.set_time("sim_time", duration=tl.end * 1e-9, play_state="paused")
                    v.shot(args.out / "validation.png")
                finally:
                    v.close()
        finally:
            display.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
