#!/usr/bin/env python3
"""`ncs report` of a run and of a campaign: every figure a valid, non-blank PNG with its
SVG beside it, and an HTML page that loads nothing from the network.

usage: report_check.py NCS WORKDIR SCENARIO"""

import os
import re
import shutil
import struct
import subprocess
import sys
import xml.etree.ElementTree as ET

import matplotlib.image


def run(*args):
    res = subprocess.run(args, capture_output=True, text=True, timeout=600)
    if res.returncode != 0:
        sys.exit(f"FAIL: {' '.join(args)} exited {res.returncode}:\n{res.stdout}\n{res.stderr}")
    return res.stdout


def check_png(path):
    with open(path, "rb") as f:
        head = f.read(24)
    if head[:8] != b"\x89PNG\r\n\x1a\n" or head[12:16] != b"IHDR":
        sys.exit(f"FAIL: {path} is not a PNG")
    width, height = struct.unpack(">II", head[16:24])
    if width < 200 or height < 200:
        sys.exit(f"FAIL: {path} is {width}x{height}")
    pixels = matplotlib.image.imread(path)
    # Non-blank: more than one colour, and a real share of pixels away from the background.
    flat = pixels[..., :3].reshape(-1, 3)
    background = flat[0]
    share = (abs(flat - background).sum(axis=1) > 0.05).mean()
    if pixels.std() == 0 or share < 0.01:
        sys.exit(f"FAIL: {path} is blank ({share:.4f} of its pixels differ from the background)")
    # Data: the curves are drawn in colour, axes and text in black and grey; an empty frame
    # has no coloured pixel.
    coloured = ((flat.max(axis=1) - flat.min(axis=1)) > 0.2).mean()
    if coloured < 0.001:
        sys.exit(f"FAIL: {path} shows no data (only {coloured:.5f} of its pixels are coloured)")


def check_page(page, folder, expected):
    with open(page, encoding="utf-8") as f:
        text = f.read()
    # Every attribute that loads or links something is inline data or a relative file.
    for attr, value in re.findall(r'\b(src|href|xlink:href|action|srcset)\s*=\s*"([^"]*)"', text):
        if attr == "src" and not value.startswith("data:image/png;base64,"):
            sys.exit(f"FAIL: {page}: {attr}={value[:60]!r} is not inline")
        if re.match(r"^[a-z][a-z0-9+.-]*:", value) and not value.startswith("data:"):
            sys.exit(f"FAIL: {page}: {attr}={value[:60]!r} refers to the network")
    if re.search(r"url\(|@import|<script|<link", text):
        sys.exit(f"FAIL: {page}: loads a stylesheet, script or url()")
    names = sorted(n[:-4] for n in os.listdir(folder) if n.endswith(".png"))
    for n in expected:
        if n not in names:
            sys.exit(f"FAIL: {folder}: no figure {n} (has {names})")
    for n in names:
        check_png(os.path.join(folder, n + ".png"))
        root = ET.parse(os.path.join(folder, n + ".svg")).getroot()
        if not root.tag.endswith("svg"):
            sys.exit(f"FAIL: {n}.svg is not SVG")
        if f'href="report/{n}.svg"' not in text:
            sys.exit(f"FAIL: {page} does not link {n}.svg")
    if text.count("data:image/png;base64,") != len(names):
        sys.exit(f"FAIL: {page} inlines {text.count('data:image/png;base64,')} of {len(names)} figures")
    return names


def main():
    ncs, work, scenario = sys.argv[1:4]
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    run_dir = os.path.join(work, "run")
    run(ncs, "sim", scenario, "--out", run_dir, "-q")
    print(run(ncs, "report", run_dir).strip())
    names = check_page(os.path.join(run_dir, "report.html"), os.path.join(run_dir, "report"),
                       ["states", "detectors", "inputs", "latency"])
    print(f"run: {names}")
    sweep_dir = os.path.join(work, "sweep")
    run(ncs, "sweep", scenario, "--seeds", "8", "--set", "attack.scale=0.2,1",
        "--set", "links.sensor.impair.loss=0,0.1", "--out", sweep_dir, "-q")
    print(run(ncs, "report", sweep_dir).strip())
    names = check_page(os.path.join(sweep_dir, "report.html"), os.path.join(sweep_dir, "report"),
                       ["roc_chi2", "roc_cusum", "detection_vs_0", "false_alarms", "sinopoli_1"])
    print(f"sweep: {names}")
    # A directory that is neither is refused with a message, exit 2.
    res = subprocess.run([ncs, "report", work], capture_output=True, text=True, timeout=60)
    if res.returncode != 2 or "neither a run" not in res.stderr:
        sys.exit(f"FAIL: report of {work}: exit {res.returncode}: {res.stderr}")
    print("PASS")


if __name__ == "__main__":
    main()
