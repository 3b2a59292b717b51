# Pictures of evaluation episodes (Fig. 5 / §G.2 style: black arena, a triangle per pose along the
# heading, white while moving and redder the longer the agent stands, the start green, a success's
# last pose cyan, the platform outlined in grey), captioned with `tool classify`'s call.
# Usage: python episode_pictures.py TRAJECTORIES.parquet CLASSIFIED.parquet OUT.png CAPTION EPISODE...
#   (several episodes make a contact sheet of 5 per row)
import sys, math
import polars as pl
from PIL import Image, ImageDraw
SCALE = 2  # pixels per arena unit

def triangle(d, x, y, heading, size, colour, row):
    tip = (x * SCALE, row(y))
    base = [((x - size * math.cos(heading + a)) * SCALE, row(y - size * math.sin(heading + a)))
            for a in (-0.3, 0.3)]
    d.polygon([tip] + base, fill=colour)

def picture(g, caption):
    w = 300 * SCALE
    im = Image.new('RGB', (w, w + 24), (0, 0, 0))
    d = ImageDraw.Draw(im)
    row = lambda y: 24 + (300 - y) * SCALE
    d.rectangle([240 * SCALE, row(80), 260 * SCALE, row(60)], outline=(128, 128, 128), width=2)
    d.rectangle([0, 24, w - 1, w + 23], outline=(90, 90, 90))
    x, y, h = g['x'].to_list(), g['y'].to_list(), g['heading'].to_list()
    still = 0
    for k in range(len(x)):
        still = still + 1 if k > 0 and (x[k], y[k]) == (x[k - 1], y[k - 1]) else 0
        q = int(255 * max(0.0, 1 - 0.1 * still))
        triangle(d, x[k], y[k], h[k], 10, (255, q, q), row)
    triangle(d, x[0], y[0], h[0], 18, (0, 255, 0), row)
    if (g['reward'].fill_null(0).to_list()[-1]) >= 1:
        triangle(d, x[-1], y[-1], h[-1], 18, (0, 255, 255), row)
    d.text((4, 4), caption, fill=(255, 255, 255))
    return im

traj, calls, out, caption = sys.argv[1:5]
episodes = [int(e) for e in sys.argv[5:]]
t, c = pl.read_parquet(traj), pl.read_parquet(calls)
ims = []
for e in episodes:
    call = c.filter(pl.col('episode') == e).row(0, named=True)
    ims.append(picture(t.filter(pl.col('episode') == e).sort('t'),
                       f'{caption} episode {e}: {call["class"]} ({call["confidence"]:.2f})'))
cols = min(5, len(ims))
w, h = ims[0].size
rows = (len(ims) + cols - 1) // cols
sheet = Image.new('RGB', (cols * w + (cols - 1) * 6, rows * h + (rows - 1) * 6), (60, 60, 60))
for i, im in enumerate(ims):
    sheet.paste(im, ((i % cols) * (w + 6), (i // cols) * (h + 6)))
sheet.save(out)
