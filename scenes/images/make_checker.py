"""Writes checker.png: an 8 x 8 checkerboard with a colour ramp, so a texture's orientation and
filtering show at a glance (our own image; run with the project's .venv)."""
import pathlib

from PIL import Image

SIZE, CELLS = 256, 8
image = Image.new("RGB", (SIZE, SIZE))
for y in range(SIZE):
    for x in range(SIZE):
        on = ((x * CELLS // SIZE) + (y * CELLS // SIZE)) % 2 == 0
        ramp = x / (SIZE - 1), 1 - y / (SIZE - 1)
        if on:
            image.putpixel((x, y), (int(230 * ramp[0] + 25), int(200 * ramp[1] + 40), 60))
        else:
            image.putpixel((x, y), (235, 232, 220))
image.save(pathlib.Path(__file__).with_name("checker.png"))
