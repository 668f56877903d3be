"""A self-contained HTML report: inline SVG only, no scripts or external assets.

Per motion: the method's curve with τ and the key poses marked, a contact sheet of the key
poses as stick figures seen from the front and the side, and the numbers. Frames are labelled
`keyposes.frame_start + index`: the scene frames the markers carry where the motion came from
Blender, 0-based indices for a file read by the core. Tables (the seed's
table, consistency) go in as plain HTML tables.
"""

import html

import numpy as np

from .motion import upright
from .pool import replacing

CURVE_W, CURVE_H = 900, 160
FIGURE = 90  # px per stick figure view
MAX_FIGURES = 40


def _polyline(xs, ys, **attrs):
    pts = " ".join(f"{x:.1f},{y:.1f}" for x, y in zip(xs, ys))
    extra = " ".join(f'{k.replace("_", "-")}="{v}"' for k, v in attrs.items())
    return f'<polyline points="{pts}" fill="none" {extra}/>'


def curve_group(keyposes, fps):
    """SVG elements of the detector's curve over time, τ dashed, key poses as red ticks."""
    n = max(keyposes.n_frames, 2)
    pad = 30
    x = lambda f: pad + (CURVE_W - 2 * pad) * f / (n - 1)  # noqa: E731
    parts = [f'<rect width="{CURVE_W}" height="{CURVE_H}" fill="#fff"/>']
    top, bottom = 10, CURVE_H - 25
    if keyposes.curve is not None and len(keyposes.curve):
        c = np.nan_to_num(np.asarray(keyposes.curve, dtype=float))
        step = max(1, len(c) // 1500)  # a point per pixel is plenty
        hi = max(float(c.max()), keyposes.threshold or 0.0, 1e-12)
        y = lambda v: bottom - (bottom - top) * v / hi  # noqa: E731
        idx = np.arange(0, len(c), step)
        parts.append(_polyline(x(idx), y(c[idx]), stroke="#3465a4", stroke_width="1.2"))
        if keyposes.threshold is not None:
            ty = y(keyposes.threshold)
            parts.append(f'<line x1="{pad}" x2="{CURVE_W - pad}" y1="{ty:.1f}" y2="{ty:.1f}" '
                         f'stroke="#888" stroke-dasharray="4 3"/><text x="{CURVE_W - pad + 2}" '
                         f'y="{ty + 4:.1f}" font-size="10">τ</text>')
    for f in keyposes.frames:
        parts.append(f'<line x1="{x(f):.1f}" x2="{x(f):.1f}" y1="{top}" y2="{bottom}" stroke="#cc0000" '
                     f'stroke-width="1"><title>frame {keyposes.frame_start + int(f)}</title></line>')
    seconds = n / fps
    tick = max(0.5, round(seconds / 10, 1))
    for s in np.arange(0, seconds + 1e-9, tick):
        parts.append(f'<text x="{x(s * fps):.1f}" y="{CURVE_H - 8}" font-size="10" text-anchor="middle">'
                     f'{s:g}s</text>')
    return "".join(parts)


def _facing(pose, names, mapping):
    """Rotation (about Z) that turns the pose to face the viewer, from its hip line."""
    if mapping and "hip_l" in mapping and "hip_r" in mapping:
        across = pose[names.index(mapping["hip_l"])] - pose[names.index(mapping["hip_r"])]
        a = -np.arctan2(across[1], across[0])
        c, s = np.cos(a), np.sin(a)
        return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    return np.eye(3)


def contact_sheet_group(motion, frames, mapping=None, first=0):
    """SVG elements of each key pose as two stick figures, front (X-Z) and side (Y-Z), and their height.
    `frames` index the motion; the labels say `first` + index."""
    frames = list(frames)[:MAX_FIGURES]
    if not frames:
        return '<text x="30" y="20" font-size="12">No key poses.</text>', 30
    poses = motion.positions[frames]
    turned = []
    for pose in poses:
        centred = pose - pose.mean(axis=0)
        turned.append(centred @ _facing(pose, motion.names, mapping).T)
    turned = np.nan_to_num(np.array(turned))
    span = max(float(np.abs(turned).max()), 1e-9)
    scale = 0.45 * FIGURE / span
    cell_w, per_row = 2 * FIGURE + 10, max(1, CURVE_W // (2 * FIGURE + 10))
    rows = (len(frames) + per_row - 1) // per_row
    height = rows * (FIGURE + 18)
    parts = []
    for k, (frame, pose) in enumerate(zip(frames, turned)):
        ox, oy = (k % per_row) * cell_w, (k // per_row) * (FIGURE + 18)
        for view, axis in enumerate((0, 1)):  # front: x across; side: y across
            cx, cy = ox + FIGURE / 2 + view * FIGURE, oy + FIGURE / 2
            for j, p in enumerate(motion.parents):
                if p < 0:
                    continue
                x1, y1 = cx + scale * pose[p, axis], cy - scale * pose[p, 2]
                x2, y2 = cx + scale * pose[j, axis], cy - scale * pose[j, 2]
                parts.append(f'<line x1="{x1:.1f}" y1="{y1:.1f}" x2="{x2:.1f}" y2="{y2:.1f}" '
                             f'stroke="#{"333" if view == 0 else "777"}" stroke-width="2" stroke-linecap="round"/>')
        parts.append(f'<text x="{ox + FIGURE:.0f}" y="{oy + FIGURE + 12}" font-size="11" text-anchor="middle">'
                     f'frame {first + int(frame)} · {frame / motion.fps:.2f}s</text>')
    return "".join(parts), height


def motion_svg(motion, keyposes):
    """One SVG per motion: the curve above, the contact sheet below (a lying rig stood up, as the
    detectors see it: `motion.upright`)."""
    points = keyposes.body_points
    if "pelvis" in points and "head" in points:
        motion = upright(motion, points["pelvis"], points["head"])[0]
    sheet, sheet_h = contact_sheet_group(motion, keyposes.frames, keyposes.body_points, keyposes.frame_start)
    height = CURVE_H + sheet_h + 10
    return (f'<svg xmlns="http://www.w3.org/2000/svg" width="{CURVE_W}" height="{height}" '
            f'viewBox="0 0 {CURVE_W} {height}"><rect width="{CURVE_W}" height="{height}" fill="#fff"/>'
            f'<g>{curve_group(keyposes, keyposes.fps)}</g>'
            f'<g transform="translate(0,{CURVE_H + 10})">{sheet}</g></svg>')


def table_html(headers, rows):
    head = "".join(f"<th>{html.escape(str(h))}</th>" for h in headers)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(_fmt(v))}</td>" for v in r) + "</tr>" for r in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


def _fmt(v):
    return f"{v:.1f}" if isinstance(v, float) else str(v)


def motion_section(title, motion, keyposes, numbers=None):
    """One motion: its numbers, curve and contact sheet."""
    stats = {"key poses": len(keyposes.frames), "frames": keyposes.n_frames, "fps": f"{keyposes.fps:g}",
             "method": keyposes.method, **(numbers or {})}
    facts = "".join(f"<li><b>{html.escape(str(k))}</b>: {html.escape(str(v))}</li>" for k, v in stats.items())
    warn = "".join(f"<p class='warn'>{html.escape(w)}</p>" for w in keyposes.warnings)
    return (f"<section><h2>{html.escape(title)}</h2><ul class='facts'>{facts}</ul>{warn}"
            f"{motion_svg(motion, keyposes)}</section>")


def page(title, sections):
    style = ("body{font:14px sans-serif;margin:2em;color:#222}section{margin-bottom:2.5em}"
             "table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}"
             "ul.facts{list-style:none;padding:0;display:flex;gap:1.5em;flex-wrap:wrap}.warn{color:#a40}")
    return (f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
            f"<style>{style}</style></head><body><h1>{html.escape(title)}</h1>{''.join(sections)}</body></html>")


def write(path, title, sections):
    """The page, written whole or not at all."""
    with replacing(path) as f:
        f.write(page(title, sections))
