#!/usr/bin/env python3
"""Drag-follow latency in the real planner window: under Xvfb, XTest pointer and key events draw radial
cuts with the mouse, and the planner (`--drag-report`) prints how long after the last pointer move the map
showed the draft. Needs xvfb and libxtst6 (Debian); standard library only.

    python3 scripts/window_drag.py [--drags 6] [--binary target/release/keratoplan]
"""
import argparse
import ctypes
import math
import os
import re
import statistics
import subprocess
import tempfile
import time

parser = argparse.ArgumentParser()
parser.add_argument("--drags", type=int, default=6)
parser.add_argument("--binary", default="target/release/keratoplan")
parser.add_argument("--display", default=":97")
args = parser.parse_args()

xvfb = subprocess.Popen(["Xvfb", args.display, "-screen", "0", "1600x1000x24"],
                        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
time.sleep(1.0)
log = tempfile.NamedTemporaryFile("w+", suffix=".log", delete=False)
runtime = tempfile.mkdtemp()
planner = subprocess.Popen([args.binary, "gui", "--mesh", "standard", "--no-autosave", "--drag-report"],
                           env=dict(os.environ, DISPLAY=args.display, XDG_RUNTIME_DIR=runtime),
                           stdout=log, stderr=log)
try:
    x11 = ctypes.CDLL("libX11.so.6")
    xtst = ctypes.CDLL("libXtst.so.6")
    x11.XOpenDisplay.restype = ctypes.c_void_p
    x11.XDefaultRootWindow.restype = ctypes.c_ulong
    x11.XStringToKeysym.restype = ctypes.c_ulong
    display = ctypes.c_void_p(x11.XOpenDisplay(args.display.encode()))
    assert display.value, f"cannot open display {args.display}"

    class Attributes(ctypes.Structure):
        _fields_ = [("x", ctypes.c_int), ("y", ctypes.c_int), ("width", ctypes.c_int),
                    ("height", ctypes.c_int), ("rest", ctypes.c_byte * 256)]

    def planner_window():
        root, parent = ctypes.c_ulong(), ctypes.c_ulong()
        children, count = ctypes.POINTER(ctypes.c_ulong)(), ctypes.c_uint()
        x11.XQueryTree(display, ctypes.c_ulong(x11.XDefaultRootWindow(display)), ctypes.byref(root),
                       ctypes.byref(parent), ctypes.byref(children), ctypes.byref(count))
        for i in range(count.value):
            a = Attributes()
            x11.XGetWindowAttributes(display, ctypes.c_ulong(children[i]), ctypes.byref(a))
            if a.width >= 1000:
                return children[i], a
        return None, None

    # Start-up solves (preview, then standard for both plans) take about 10-12 s on two cores.
    window = None
    for _ in range(60):
        window, attributes = planner_window()
        if window:
            break
        time.sleep(0.5)
    assert window, "the planner window did not appear"
    time.sleep(14.0)
    # Without a window manager nothing gives the window the keyboard focus.
    x11.XSetInputFocus(display, ctypes.c_ulong(window), 2, 0)

    def flush():
        x11.XFlush(display)

    def move(x, y):
        xtst.XTestFakeMotionEvent(display, 0, int(round(attributes.x + x)), int(round(attributes.y + y)), 0)
        flush()

    def button(down):
        xtst.XTestFakeButtonEvent(display, 1, int(down), 0)
        flush()

    def tap(*names):
        codes = [x11.XKeysymToKeycode(display, x11.XStringToKeysym(n.encode())) for n in names]
        for c in codes:
            xtst.XTestFakeKeyEvent(display, c, 1, 0)
        for c in reversed(codes):
            xtst.XTestFakeKeyEvent(display, c, 0, 0)
        flush()

    # The default 1280x800 layout, top camera: the apex at the viewport's centre, 41 pixels per mm.
    cx, cy, scale = 592.5, 398.0, 41.0

    def at(r_mm, deg):
        t = math.radians(deg)
        return cx + scale * r_mm * math.cos(t), cy - scale * r_mm * math.sin(t)

    move(cx, cy)
    time.sleep(0.3)
    tap("2")  # the Radial tool
    time.sleep(0.3)
    for k in range(args.drags):
        deg = 20 + 30 * k
        move(*at(1.52, deg))
        time.sleep(0.1)
        button(True)
        time.sleep(0.05)
        # 40 moves 16 ms apart (a 60 Hz mouse), out along the meridian and 10 deg round.
        for i in range(41):
            f = i / 40
            move(*at(3.0 + 2.0 * f, deg + 10 * f))
            time.sleep(0.016)
        time.sleep(1.5)
        button(False)
        time.sleep(9.0)  # the standard solve of the released plan
        tap("Control_L", "z")
        time.sleep(2.0)
finally:
    planner.terminate()
    planner.wait()
    xvfb.terminate()

log.seek(0)
shown = [float(m) for m in re.findall(r"showed the last pointer move's draft (\d+) ms", log.read())]
assert shown, f"no drag was reported; see {log.name}"
shown.sort()
print(f"map on screen after the last pointer move, {len(shown)} drags: median {statistics.median(shown):.0f} ms, "
      f"min {shown[0]:.0f}, max {shown[-1]:.0f} ({', '.join(f'{v:.0f}' for v in shown)})")
