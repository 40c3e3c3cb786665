#!/usr/bin/env python3
"""Writes canopy's test ONNX models (docs/perception.md).

usage: make_models.py OUT_DIR

- glyph.onnx: a YOLO11-layout detector whose weights are computed, not
  trained. It finds the simulator's hue-keyed glyphs (every class painted
  in its own saturated hue, its pictogram in a darker shade of the same
  hue): per-pixel hue quantisation on the rows and columns through cell
  centres every 4 px, then along that row and column the first and last
  pixel of the run of the centre's class (max pooling of
  coordinate-weighted run starts/ends), so a box is exact for a rectangle
  even beside another of its class. A coarse level on the 4-px samples
  (cells every 16 px, runs up to 192 px each way) covers big glyphs.
  Input images [1,3,384,640] (ultralytics' rectangular imgsz=(384, 640)),
  output output0 [1,18,16320] (cx, cy, w, h in input pixels, then 14
  class scores), and ultralytics' metadata (names, imgsz, stride, task).
- glyph_t.onnx: the same with the output transposed, [1,16320,18].
- const_*.onnx: tiny models whose output is a constant (decoding and NMS
  unit tests), one per layout, plus models with broken shapes or metadata.

Needs numpy and onnx (scripts/setup/perception.sh installs them).
"""

import os
import sys

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

OPSET = 17
IR_VERSION = 8

# 14 classes: canopy's labels (the paper's Table I) in canopy's order, then
# the background class the paper's dataset has. apriltag and negative are
# never fired by the glyph model (tags come from the tag detector).
NAMES = [
    "left", "right", "straight", "pickup", "cafe", "convenience_store",
    "hamburger_store", "pharmacy", "hamburger", "iced_coffee", "hot_coffee",
    "medicine", "apriltag", "negative",
]

# Normalised colour (rgb / max) of each glyph class; must match
# sim/src/camera/palette.rs. Every pattern has a channel at 1 and one at 0,
# with steps of 0.5, so two classes are >= 0.5 apart.
PALETTE = {
    "left": (1.0, 0.0, 0.0),
    "right": (0.0, 0.0, 1.0),
    "straight": (0.0, 1.0, 0.0),
    "pickup": (1.0, 1.0, 0.0),
    "cafe": (1.0, 0.5, 0.0),
    "convenience_store": (0.0, 1.0, 1.0),
    "hamburger_store": (1.0, 0.0, 1.0),
    "pharmacy": (0.0, 1.0, 0.5),
    "hamburger": (1.0, 0.0, 0.5),
    "iced_coffee": (0.0, 0.5, 1.0),
    "hot_coffee": (0.5, 0.0, 1.0),
    "medicine": (0.5, 1.0, 0.0),
}
GLYPHS = [n for n in NAMES if n in PALETTE]
HUE_TOL = 0.4  # largest |2n - round(2n)| of a glyph pixel (n = rgb / max)
MIN_BRIGHT = 0.25  # darker pixels carry no hue
BIG = 10000.0


def names_meta(names):
    return "{" + ", ".join(f"{i}: '{n}'" for i, n in enumerate(names)) + "}"


def metadata(model, names, imgsz):
    meta = {
        "description": "canopy glyph detector (computed weights, not trained)",
        "author": "canopy",
        "version": "8.3.0",
        "license": "AGPL-3.0 License (ultralytics layout)",
        "stride": "32",
        "task": "detect",
        "batch": "1",
        "imgsz": f"[{imgsz[0]}, {imgsz[1]}]",
        "names": names_meta(names),
    }
    for k, v in meta.items():
        p = model.metadata_props.add()
        p.key = k
        p.value = v


class G:
    """A tiny graph builder."""

    def __init__(self):
        self.nodes, self.inits, self.n = [], [], 0

    def name(self, p):
        self.n += 1
        return f"{p}_{self.n}"

    def const(self, arr, p="c"):
        nm = self.name(p)
        self.inits.append(numpy_helper.from_array(np.asarray(arr), nm))
        return nm

    def op(self, op, inputs, p=None, **attrs):
        out = self.name(p or op.lower())
        self.nodes.append(helper.make_node(op, inputs, [out], **attrs))
        return out

    def i64(self, v):
        return self.const(np.array(v, dtype=np.int64), "i")

    def f(self, v):
        return self.const(np.array(v, dtype=np.float32), "f")

    def slice(self, x, axis, start, end, step):
        return self.op("Slice", [x, self.i64([start]), self.i64([end]), self.i64([axis]), self.i64([step])])


def runs_1d(g, lab, axis, length, stride, off, window):
    """First and last index of the run of equal labels through each cell
    centre (off + stride*j) along `axis` (3 = x, 2 = y) of the label map
    `lab`, searching `window` samples each way: the last run start at or
    before the centre and the first run end at or after it (max pooling of
    coordinate-weighted start/end maps). Returns (first, last, found)."""
    shape = [1, 1, 1, 1]
    shape[axis] = length
    coord = np.arange(length, dtype=np.float32).reshape(shape)
    pad_begin = [0] * 8
    pad_begin[axis] = 1
    pad_end = [0] * 8
    pad_end[4 + axis] = 1
    none = g.f(-1.0)
    prev = g.slice(g.op("Pad", [lab, g.i64(pad_begin), none]), axis, 0, length, 1)
    nxt = g.slice(g.op("Pad", [lab, g.i64(pad_end), none]), axis, 1, length + 1, 1)
    on = g.op("Cast", [g.op("Greater", [lab, g.f(0.5)])], to=TensorProto.FLOAT)
    start = g.op("Mul", [on, g.op("Cast", [g.op("Not", [g.op("Equal", [lab, prev])])], to=TensorProto.FLOAT)])
    end = g.op("Mul", [on, g.op("Cast", [g.op("Not", [g.op("Equal", [lab, nxt])])], to=TensorProto.FLOAT)])
    fval = g.op("Mul", [start, g.const(coord + 1.0)])
    lval = g.op("Mul", [end, g.const(BIG - coord)])
    k = [1, 1]
    k[axis - 2] = window
    s = [1, 1]
    s[axis - 2] = stride
    # Window [c - window + 1, c] for the run start.
    pads = [0, 0, 0, 0]
    pads[axis - 2] = window - 1 - off
    fmax = g.op("MaxPool", [fval], kernel_shape=k, strides=s, pads=pads)
    # Window [c, c + window - 1] for the run end.
    lsl = g.slice(lval, axis, off, length, 1)
    pads = [0, 0, 0, 0]
    pads[axis - 2 + 2] = window - 1
    lmax = g.op("MaxPool", [lsl], kernel_shape=k, strides=s, pads=pads)
    n = (length - off + stride - 1) // stride
    fmax = g.slice(fmax, axis, 0, n, 1)
    lmax = g.slice(lmax, axis, 0, n, 1)
    first = g.op("Sub", [fmax, g.f(1.0)])
    last = g.op("Sub", [g.f(BIG), lmax])
    found = g.op("Mul", [
        g.op("Cast", [g.op("Greater", [fmax, g.f(0.5)])], to=TensorProto.FLOAT),
        g.op("Cast", [g.op("Greater", [lmax, g.f(0.5)])], to=TensorProto.FLOAT),
    ])
    return first, last, found


def labels(g, x):
    """Per-pixel glyph class (index in NAMES + 1; 0 none) of an RGB 0-1
    tensor: hue quantised to steps of 0.5 of the brightest channel."""
    mx = g.op("ReduceMax", [x], axes=[1], keepdims=1)
    r = g.op("Div", [g.f(2.0), g.op("Add", [mx, g.f(0.02)])])
    n2 = g.op("Mul", [x, r])
    q = g.op("Round", [n2])
    err = g.op("ReduceMax", [g.op("Abs", [g.op("Sub", [n2, q])])], axes=[1], keepdims=1)
    code = g.op("Conv", [q, g.const(np.array([9, 3, 1], np.float32).reshape(1, 3, 1, 1))])
    table = np.zeros(27, np.float32)
    for nm, (r_, g_, b_) in PALETTE.items():
        table[int(round(18 * r_ + 6 * g_ + 2 * b_))] = NAMES.index(nm) + 1
    lab = g.op("Gather", [g.const(table), g.op("Cast", [code], to=TensorProto.INT64)], axis=0)
    ok = g.op("And", [g.op("Less", [err, g.f(HUE_TOL)]), g.op("Greater", [mx, g.f(MIN_BRIGHT)])])
    return g.op("Mul", [lab, g.op("Cast", [ok], to=TensorProto.FLOAT)])


def boxes(g, lab_c, xr, yr, scale, score, min_px, cell_y):
    """One level's output [1,4+nc,n]: `lab_c` the label at the cell
    centres [1,1,a,b], `xr`/`yr` the runs through them, `cell_y` the cell
    centres' y in input pixels [a]."""
    (x_first, x_last, fx), (y_first, y_last, fy) = xr, yr
    sc = g.f(scale)
    x1 = g.op("Mul", [x_first, sc])
    x2 = g.op("Mul", [g.op("Add", [x_last, g.f(1.0)]), sc])
    y1 = g.op("Mul", [y_first, sc])
    y2 = g.op("Mul", [g.op("Add", [y_last, g.f(1.0)]), sc])
    w = g.op("Sub", [x2, x1])
    h = g.op("Sub", [y2, y1])
    big_enough = g.op("Mul", [
        g.op("Cast", [g.op("Greater", [w, g.f(min_px)])], to=TensorProto.FLOAT),
        g.op("Cast", [g.op("Greater", [h, g.f(min_px)])], to=TensorProto.FLOAT),
    ])
    valid = g.op("Mul", [g.op("Mul", [fx, fy]), big_enough])
    # A row near the top or bottom of a glyph seen at an angle (its top and
    # bottom edges slant) crosses only part of it: cells must lie
    # 1 + 0.2 * max(h - 8, 0) px inside the vertical run (never on its
    # first or last row).
    cy_c = g.const(np.asarray(cell_y, np.float32).reshape(1, 1, -1, 1))
    margin = g.op("Add", [g.op("Mul", [g.op("Relu", [g.op("Sub", [h, g.f(8.0)])]), g.f(0.2)]), g.f(1.0)])
    inside = g.op("Mul", [
        g.op("Cast", [g.op("Not", [g.op("Less", [g.op("Sub", [cy_c, y1]), margin])])], to=TensorProto.FLOAT),
        g.op("Cast", [g.op("Not", [g.op("Less", [g.op("Sub", [y2, cy_c]), margin])])], to=TensorProto.FLOAT),
    ])
    valid = g.op("Mul", [valid, inside])
    cx = g.op("Mul", [g.op("Add", [x1, x2]), g.f(0.5)])
    cy = g.op("Mul", [g.op("Add", [y1, y2]), g.f(0.5)])
    box = g.op("Concat", [cx, cy, w, h], axis=1)  # [1,4,a,b]
    nc = len(NAMES)
    codes = np.array([i + 1 if n in PALETTE else -1 for i, n in enumerate(NAMES)], np.float32)
    onehot = g.op("Cast", [g.op("Equal", [lab_c, g.const(codes.reshape(1, nc, 1, 1))])], to=TensorProto.FLOAT)
    # Among the cells of one glyph the biggest box scores highest, so NMS
    # keeps the full extent of a glyph seen at an angle (a trapezoid whose
    # top rows are short): score + 0.1 * A / (A + 400), A the box area.
    area = g.op("Mul", [w, h])
    bonus = g.op("Mul", [g.op("Div", [area, g.op("Add", [area, g.f(400.0)])]), g.f(0.1)])
    conf = g.op("Add", [bonus, g.f(score)])
    scores = g.op("Mul", [onehot, g.op("Mul", [valid, conf])])
    both = g.op("Concat", [box, scores], axis=1)  # [1,4+nc,a,b]
    return g.op("Reshape", [both, g.i64([1, 4 + nc, -1])])


def glyph_model(path, transposed, hh=384, ww=640):
    g = G()
    x = "images"
    off, st = 2, 4
    rows = labels(g, g.slice(x, 2, off, hh, st))  # [1,1,hh/4,ww]
    cols = labels(g, g.slice(x, 3, off, ww, st))  # [1,1,hh,ww/4]
    centre = g.slice(rows, 3, off, ww, st)  # [1,1,hh/4,ww/4]
    fine = boxes(g, centre,
                 runs_1d(g, rows, 3, ww, st, off, 32),
                 runs_1d(g, cols, 2, hh, st, off, 32), 1.0, 0.85, 2.5,
                 [off + st * i + 0.5 for i in range(hh // st)])
    # Coarse level on the 4-px label samples: cells every 16 px, runs up to
    # 192 px each way, boxes to 4 px.
    a, b = hh // st, ww // st
    ccentre = g.slice(g.slice(centre, 2, off, a, st), 3, off, b, st)
    coarse_x = runs_1d(g, g.slice(centre, 2, off, a, st), 3, b, st, off, 48)
    coarse_y = runs_1d(g, g.slice(centre, 3, off, b, st), 2, a, st, off, 48)
    coarse = boxes(g, ccentre, coarse_x, coarse_y, 4.0, 0.75, 12.0,
                   [4.0 * (off + st * i) + 2.0 for i in range(a // st)])
    out = g.op("Concat", [fine, coarse], axis=2)
    nanch = (hh // 4) * (ww // 4) + (hh // 16) * (ww // 16)
    nc = len(NAMES)
    if transposed:
        out = g.op("Transpose", [out], perm=[0, 2, 1])
        oshape = [1, nanch, 4 + nc]
    else:
        oshape = [1, 4 + nc, nanch]
    g.nodes.append(helper.make_node("Identity", [out], ["output0"]))
    graph = helper.make_graph(
        g.nodes, "canopy_glyph",
        [helper.make_tensor_value_info("images", TensorProto.FLOAT, [1, 3, hh, ww])],
        [helper.make_tensor_value_info("output0", TensorProto.FLOAT, oshape)],
        initializer=g.inits,
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", OPSET)],
                              producer_name="canopy make_models.py")
    model.ir_version = IR_VERSION
    metadata(model, NAMES, (hh, ww))
    onnx.checker.check_model(model)
    onnx.save(model, path)


def const_model(path, out, in_shape, names, out_dtype=TensorProto.FLOAT, meta=True, dynamic=False):
    """A model whose output0 is `out` whatever the input (input x 0 + c)."""
    g = G()
    c = g.const(out.astype(np.float32))
    # Depend on the input so the runtime cannot drop it: sum(x) * 0 + c.
    s = g.op("ReduceSum", ["images"], keepdims=0)
    z = g.op("Mul", [s, g.f(0.0)])
    y = g.op("Add", [c, z])
    if out_dtype != TensorProto.FLOAT:
        y = g.op("Cast", [y], to=out_dtype)
    g.nodes.append(helper.make_node("Identity", [y], ["output0"]))
    # A dynamic export (ultralytics dynamic=True) declares symbolic sizes.
    decl_in = [1, 3, "height", "width"] if dynamic else in_shape
    decl_out = [1, out.shape[1], "anchors"] if dynamic else list(out.shape)
    graph = helper.make_graph(
        g.nodes, "canopy_const",
        [helper.make_tensor_value_info("images", TensorProto.FLOAT, decl_in)],
        [helper.make_tensor_value_info("output0", out_dtype, decl_out)],
        initializer=g.inits,
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", OPSET)],
                              producer_name="canopy make_models.py")
    model.ir_version = IR_VERSION
    if meta:
        metadata(model, names, (in_shape[2], in_shape[3]))
    onnx.checker.check_model(model)
    onnx.save(model, path)


# The constant model's boxes (input pixels, 640x640): rows are
# (cx, cy, w, h, scores...) over the 14 classes; the tests in
# nodes/perception/tests/decode.rs hold the hand-computed expectations.
CONST_ROWS = [
    # Two overlapping `left` boxes (IoU 0.68): NMS keeps the 0.9 one.
    (100, 200, 40, 20, {0: 0.9}),
    (104, 200, 40, 20, {0: 0.6}),
    # A `right` box over the first: other class, kept.
    (100, 200, 40, 20, {1: 0.8}),
    # Below the confidence threshold (0.25).
    (400, 300, 50, 50, {2: 0.2}),
    # A cafe box, max over classes picks cafe (0.7) not pickup (0.3).
    (320, 500, 64, 32, {3: 0.3, 4: 0.7}),
]


def const_output(n_anchor):
    nc = len(NAMES)
    out = np.zeros((1, 4 + nc, n_anchor), dtype=np.float32)
    for j, (cx, cy, w, h, sc) in enumerate(CONST_ROWS):
        out[0, 0:4, j] = (cx, cy, w, h)
        for k, v in sc.items():
            out[0, 4 + k, j] = v
    return out


def main():
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    d = sys.argv[1]
    os.makedirs(d, exist_ok=True)
    glyph_model(os.path.join(d, "glyph.onnx"), False)
    glyph_model(os.path.join(d, "glyph_t.onnx"), True)
    out = const_output(8)
    const_model(os.path.join(d, "const.onnx"), out, [1, 3, 640, 640], NAMES)
    const_model(os.path.join(d, "const_t.onnx"), out.transpose(0, 2, 1).copy(), [1, 3, 640, 640], NAMES)
    const_model(os.path.join(d, "const_dynamic.onnx"), out, [1, 3, 640, 640], NAMES, dynamic=True)
    # No names metadata: the labels file must supply them.
    const_model(os.path.join(d, "const_nonames.onnx"), out, [1, 3, 640, 640], NAMES, meta=False)
    # Names lacking the classes the trees need (only two classes).
    const_model(os.path.join(d, "const_fewnames.onnx"), np.zeros((1, 6, 8), np.float32),
                [1, 3, 640, 640], ["cup", "mug"])
    # Wrong shapes: a 3-D output that matches no layout, a non-RGB input.
    const_model(os.path.join(d, "bad_output.onnx"), np.zeros((1, 7, 8), np.float32),
                [1, 3, 640, 640], NAMES)
    const_model(os.path.join(d, "bad_input.onnx"), out, [1, 1, 640, 640], NAMES)
    # A 1536-anchor 18-channel model at 256x256 (rectangle-free size check).
    const_model(os.path.join(d, "const256.onnx"), const_output(1344), [1, 3, 256, 256], NAMES)
    with open(os.path.join(d, "labels.txt"), "w") as f:
        f.write("\n".join(NAMES) + "\n")
    with open(os.path.join(d, "not_a_model.onnx"), "w") as f:
        f.write("this is not an ONNX model\n")


if __name__ == "__main__":
    main()
