#!/usr/bin/env python3
"""Checks that a screenshot of completion.html shows each added part's colour.

Usage: screenshot_colours.py SCREENSHOT.png COMPLETION.html [MIN_PIXELS]

Reads the added parts' colours from the page's data ("role":"added", ... "colour":"#rrggbb"),
then counts the screenshot's pixels of each colour's hue: saturated (HSV saturation ≥ 0.35,
value ≥ 0.2) and within 12° of its hue, since lighting changes a colour's brightness but not its
hue. Every added colour needs MIN_PIXELS (default 150) such pixels; the given parts are grey and
the other candidates pale, so neither counts. Prints one line per colour; exits 1 on a miss.
The PNG is decoded here (8-bit RGB or RGBA, not interlaced: what Chromium writes), so the
check needs nothing beyond Python's standard library.
"""
import colorsys
import re
import struct
import sys
import zlib


def read_png(path):
    data = open(path, "rb").read()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        sys.exit(f"{path}: not a PNG")
    pos, idat, width = 8, b"", None
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos:pos + 4])
        kind = data[pos + 4:pos + 8]
        body = data[pos + 8:pos + 8 + length]
        pos += 12 + length
        if kind == b"IHDR":
            width, height, depth, ctype, _, _, interlace = struct.unpack(">IIBBBBB", body)
            if depth != 8 or ctype not in (2, 6) or interlace:
                sys.exit(f"{path}: unsupported PNG (depth {depth}, colour type {ctype})")
            channels = 3 if ctype == 2 else 4
        elif kind == b"IDAT":
            idat += body
    raw = zlib.decompress(idat)
    stride = width * channels
    rows, prev = [], bytearray(stride)
    for y in range(height):
        f = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - channels] if i >= channels else 0
            b = prev[i]
            c = prev[i - channels] if i >= channels else 0
            if f == 1:
                line[i] = (line[i] + a) & 255
            elif f == 2:
                line[i] = (line[i] + b) & 255
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                pred = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                line[i] = (line[i] + pred) & 255
        rows.append(line)
        prev = line
    return width, height, channels, rows


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    png, page = sys.argv[1], sys.argv[2]
    need = int(sys.argv[3]) if len(sys.argv) > 3 else 150
    html = open(page, encoding="utf-8").read()
    colours = re.findall(r'"role":"added","score":[^,]*,"colour":"#([0-9a-f]{6})"', html)
    if not colours:
        sys.exit(f"{page}: no added part in the page's data")
    width, height, channels, rows = read_png(png)
    hues = [colorsys.rgb_to_hsv(*(int(c[i:i + 2], 16) / 255 for i in (0, 2, 4)))[0] for c in colours]
    counts = [0] * len(colours)
    for line in rows:
        for x in range(0, width * channels, channels * 2):  # every second pixel is enough
            h, s, v = colorsys.rgb_to_hsv(line[x] / 255, line[x + 1] / 255, line[x + 2] / 255)
            if s < 0.35 or v < 0.2:
                continue
            for k, hue in enumerate(hues):
                d = abs(h - hue)
                if min(d, 1 - d) * 360 <= 12:
                    counts[k] += 2
    ok = True
    for c, n in zip(colours, counts):
        good = n >= need
        ok &= good
        print(f"#{c}: {n} pixels ({'ok' if good else f'fewer than {need}'})")
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
