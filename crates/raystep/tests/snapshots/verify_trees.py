#!/usr/bin/env python3
"""Independent check of the ray-tree snapshots of tests/tree_snapshots.rs.

A from-scratch Whitted tracer in plain Python (no numpy), written from the conventions of
spec/trace-format.md sections 1.5-1.12 rather than from raystep's code:

- orthonormal camera, primary ray through the pixel's lower-left corner (i/W, j/H), j from the bottom;
- objects are local primitives under an affine matrix; rays enter through M^-1, the local direction is
  normalized, t_world = t_local / |M^-1 d|, normals leave through M^-T; t_min = 1e-5 in local units;
- the sphere by the quadratic formula, the box by slabs, the square as the two-sided plane z = 0, the
  triangle by plane intersection + barycentric areas (not Moller-Trumbore), Phong-interpolated
  normals normalize(a Na + b Nb + c Nc);
- normals flipped to face the ray (leaving when d.N > 0); ambient times kt when leaving;
- Blinn-Phong, no light (and no shadow ray) when N.L <= 0; f = min(1, 1/(a + b d + c d^2));
- shadow attenuation = product of kt over every surface crossed before the light, 0 if opaque;
- reflection R = d - 2 (d.N) N and Snell refraction while depth < max depth; TIR when sin^2 > 1;
- colour clamped to [0, 1] and truncated to bytes.

The scenes are transcribed by hand from scenes/tests/*.ray. For each snapshot the script prints the
expected `raytree v1` dump (same line format as raystep's to_text) and compares it, line by line, with
the snapshot file. Run: python3 tests/snapshots/verify_trees.py (exit status 1 on any difference).
"""

import math
import os
import sys

EPS = 1e-5


# --- small vector / matrix helpers ---------------------------------------------------------------
def add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def mul(a, s):
    return (a[0] * s, a[1] * s, a[2] * s)


def hadamard(a, b):
    return (a[0] * b[0], a[1] * b[1], a[2] * b[2])


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def length(a):
    return math.sqrt(dot(a, a))


def norm(a):
    return mul(a, 1.0 / length(a))


def mat_vec(m, v):
    return tuple(m[r][0] * v[0] + m[r][1] * v[1] + m[r][2] * v[2] for r in range(3))


def mat_mul(a, b):
    return [[sum(a[r][k] * b[k][c] for k in range(3)) for c in range(3)] for r in range(3)]


def transpose(m):
    return [[m[c][r] for c in range(3)] for r in range(3)]


def inverse(m):
    (a, b, c), (d, e, f), (g, h, i) = m
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    cof = [
        [e * i - f * h, -(d * i - f * g), d * h - e * g],
        [-(b * i - c * h), a * i - c * g, -(a * h - b * g)],
        [b * f - c * e, -(a * f - c * d), a * e - b * d],
    ]
    return [[cof[c][r] / det for c in range(3)] for r in range(3)]


N_AIR = 1.0003
IDENT = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]


class Affine:
    """x -> L x + t."""

    def __init__(self, lin=None, t=(0.0, 0.0, 0.0)):
        self.lin = lin or IDENT
        self.t = t

    def then_inner(self, inner):
        """self * inner (inner applied first)."""
        return Affine(mat_mul(self.lin, inner.lin), add(mat_vec(self.lin, inner.t), self.t))


def translate(x, y, z):
    return Affine(IDENT, (x, y, z))


def scale(x, y=None, z=None):
    if y is None:
        y = z = x
    return Affine([[x, 0.0, 0.0], [0.0, y, 0.0], [0.0, 0.0, z]])


def rotate(ax, ay, az, ang):
    k = norm((ax, ay, az))
    c, s = math.cos(ang), math.sin(ang)
    x, y, z = k
    C = 1 - c
    return Affine([
        [c + x * x * C, x * y * C - z * s, x * z * C + y * s],
        [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
        [z * x * C - y * s, z * y * C + x * s, c + z * z * C],
    ])


def compose(*ts):
    m = Affine()
    for t in ts:
        m = m.then_inner(t)
    return m


def mat(**kw):
    m = dict(ke=(0, 0, 0), ka=(0, 0, 0), kd=(0, 0, 0), ks=(0, 0, 0), kr=(0, 0, 0), kt=(0, 0, 0), n=0.0, index=1.0)
    m.update(kw)
    return m


class Obj:
    def __init__(self, kind, xf, m, tri=None):
        self.kind, self.m, self.tri = kind, m, tri
        self.lin, self.t = xf.lin, xf.t
        self.inv = inverse(xf.lin)
        self.normal_m = transpose(self.inv)


# --- local intersections: return (t_local, local_normal, extra) or None --------------------------
def hit_sphere(o, d):
    b = dot(o, d)
    c = dot(o, o) - 1.0
    disc = b * b - c
    if disc < 0:
        return None
    s = math.sqrt(disc)
    for t in (-b - s, -b + s):
        if t > EPS:
            return t, add(o, mul(d, t)), None
    return None


def hit_box(o, d):
    tn, tf, an, af = -math.inf, math.inf, None, None
    for k in range(3):
        if d[k] == 0:
            if abs(o[k]) > 0.5:
                return None
            continue
        t0, t1 = (-0.5 - o[k]) / d[k], (0.5 - o[k]) / d[k]
        if t0 > t1:
            t0, t1 = t1, t0
        if t0 > tn:
            tn, an = t0, k
        if t1 < tf:
            tf, af = t1, k
    if tn > tf:
        return None
    for t, k in ((tn, an), (tf, af)):
        if t > EPS:
            p = add(o, mul(d, t))
            n = [0.0, 0.0, 0.0]
            n[k] = 1.0 if p[k] > 0 else -1.0
            return t, tuple(n), None
    return None


def hit_square(o, d):
    if d[2] == 0:
        return None
    t = -o[2] / d[2]
    if t <= EPS:
        return None
    p = add(o, mul(d, t))
    if abs(p[0]) > 0.5 or abs(p[1]) > 0.5:
        return None
    return t, (0.0, 0.0, -1.0 if d[2] > 0 else 1.0), None


def hit_triangle(o, d, tri):
    (a, b, c), (na, nb, nc) = tri
    n = cross(sub(b, a), sub(c, a))
    den = dot(n, d)
    if den == 0:
        return None
    t = dot(n, sub(a, o)) / den
    if t <= EPS:
        return None
    p = add(o, mul(d, t))
    area = dot(n, n)
    alpha = dot(cross(sub(b, p), sub(c, p)), n) / area
    beta = dot(cross(sub(c, p), sub(a, p)), n) / area
    gamma = dot(cross(sub(a, p), sub(b, p)), n) / area
    if min(alpha, beta, gamma) < 0:
        return None
    ns = add(add(mul(na, alpha), mul(nb, beta)), mul(nc, gamma))
    return t, ns, (n, (alpha, beta, gamma))


def intersect(objs, o, d, t_max=math.inf):
    best = None
    for i, ob in enumerate(objs):
        ol = mat_vec(ob.inv, sub(o, ob.t))
        dl = mat_vec(ob.inv, d)
        ln = length(dl)
        dl = mul(dl, 1.0 / ln)
        if ob.kind == "sphere":
            h = hit_sphere(ol, dl)
        elif ob.kind == "box":
            h = hit_box(ol, dl)
        elif ob.kind == "square":
            h = hit_square(ol, dl)
        else:
            h = hit_triangle(ol, dl, ob.tri)
        if h is None:
            continue
        t = h[0] / ln
        if t >= t_max:
            continue
        if best is None or t < best["t"]:
            ns = norm(mat_vec(ob.normal_m, h[1]))
            ng = norm(mat_vec(ob.normal_m, h[2][0])) if h[2] else ns
            best = dict(t=t, obj=i, p=add(o, mul(d, t)), ns=ns, ng=ng, bary=h[2][1] if h[2] else None)
    return best


# --- printing like raystep's to_text ---------------------------------------------------------------
def num(x):
    s = "%.6f" % x
    if set(s.lstrip("-")) <= set("0."):
        return s.lstrip("-")
    return s


def v3(v):
    return "(%s %s %s)" % tuple(num(c) for c in v)


def label(objs, i):
    return "%s#%d" % ({"tri": "trimesh"}.get(objs[i].kind, objs[i].kind), i)


class Scene:
    def __init__(self, name, eye, viewdir, updir, objs, lights, ambient, fov_h=1.0, aspect=1.0):
        self.name, self.eye, self.objs, self.lights, self.ambient = name, eye, objs, lights, ambient
        z = norm(mul(viewdir, -1))
        x = norm(cross(updir, z))
        y = norm(cross(z, x))
        self.look, self.u, self.v = mul(z, -1), mul(x, fov_h * aspect), mul(y, fov_h)
        self.aspect = aspect


class Tracer:
    def __init__(self, sc, max_depth=3):
        self.sc, self.max_depth, self.lines = sc, max_depth, []

    def start(self, nid, kind, depth, o, d, light=None):
        s = "%s %s" % (nid, kind)
        if light is not None:
            s += " light=%d" % light
        s += " depth=%d o=%s eps=%s d=%s" % (depth, v3(o), num(EPS), v3(d))
        self.lines.append(s)
        return len(self.lines) - 1

    def shadow(self, nid, q, l, dist, depth):
        idx = self.start(nid, "shadow", depth, q, l, light=int(nid.rsplit("L", 1)[1]))
        atten, o, travelled, parts = (1.0, 1.0, 1.0), q, 0.0, ""
        while True:
            h = intersect(self.sc.objs, o, l, dist - travelled)
            if h is None:
                break
            kt = self.sc.objs[h["obj"]].m["kt"]
            travelled += h["t"]
            parts += " | crosses %s t=%s p=%s kt=%s" % (label(self.sc.objs, h["obj"]), num(travelled), v3(h["p"]), v3(kt))
            atten = hadamard(atten, kt)
            o = h["p"]
            if atten == (0, 0, 0) or atten == (0.0, 0.0, 0.0):
                break
        blocked = atten[0] == 0 and atten[1] == 0 and atten[2] == 0
        self.lines[idx] += parts + " | atten=%s end=%s" % (v3(atten), "blocked" if blocked else "reached light")
        return atten

    def trace(self, nid, kind, o, d, depth):
        idx = self.start(nid, kind, depth, o, d)
        sc = self.sc
        h = intersect(sc.objs, o, d)
        if h is None:
            self.lines[idx] += " | color=%s end=miss" % v3((0, 0, 0))
            return (0.0, 0.0, 0.0)
        m = sc.objs[h["obj"]].m
        leaving = dot(d, h["ns"]) > 0
        n = mul(h["ns"], -1) if leaving else h["ns"]
        q = h["p"]
        line = " | hit %s t=%s p=%s ng=%s ns=%s %s" % (
            label(sc.objs, h["obj"]), num(h["t"]), v3(q), v3(h["ng"]), v3(n),
            "leaving (normal flipped)" if leaving else "entering")
        if h["bary"]:
            line += " tri=0 bary=%s" % v3(h["bary"])
        line += " | mat ke=%s ka=%s kd=%s ks=%s kr=%s kt=%s n=%s index=%s" % (
            v3(m["ke"]), v3(m["ka"]), v3(m["kd"]), v3(m["ks"]), v3(m["kr"]), v3(m["kt"]), num(m["n"]), num(m["index"]))
        amb = hadamard(m["ka"], sc.ambient)
        if leaving:
            amb = hadamard(amb, m["kt"])
        color = add(m["ke"], amb)
        line += " | emissive=%s ambient=%s" % (v3(m["ke"]), v3(amb))
        v = mul(d, -1)
        for j, lt in enumerate(sc.lights, 1):
            if lt[0] == "point":
                _, pos, col, (a, b, c) = lt
                to = sub(pos, q)
                dist = length(to)
                l = mul(to, 1 / dist)
                fd = min(1.0, 1.0 / (a + b * dist + c * dist * dist))
            else:
                _, direction, col = lt
                l, dist, fd = mul(norm(direction), -1), None, 1.0
            ndl = dot(n, l)
            hv = norm(add(l, v))
            ndh = dot(n, hv)
            # No shadow ray when the term is zero: light behind the surface, or no kd and no ks.
            behind = ndl <= 0 or (m["kd"] == (0, 0, 0) and m["ks"] == (0, 0, 0))
            if behind:
                diff = spec = (0.0, 0.0, 0.0)
                s_att = (1.0, 1.0, 1.0)
            else:
                diff = mul(m["kd"], ndl)
                spec = mul(m["ks"], max(ndh, 0.0) ** int(m["n"]))
                s_att = self.shadow("%s.L%d" % (nid, j), q, l, dist if dist is not None else math.inf, depth)
            contrib = hadamard(hadamard(mul(col, fd), s_att), add(diff, spec))
            color = add(color, contrib)
            line += " | L%d L=%s N.L=%s H=%s N.H=%s" % (j, v3(l), num(ndl), v3(hv), num(ndh))
            if dist is not None:
                line += " dist=%s" % num(dist)
            line += " fdist=%s shadow=%s diffuse=%s specular=%s adds=%s" % (num(fd), v3(s_att), v3(diff), v3(spec), v3(contrib))
            if behind:
                line += " (term is zero: no shadow ray)"
        refl = m["kr"] != (0, 0, 0)
        trans = m["kt"] != (0, 0, 0)
        if not refl and not trans:
            end = "nothing to trace (no kr, no kt)"
        elif depth >= self.max_depth:
            end = "depth limit"
        else:
            traced = tir = False
            if refl:
                r = sub(d, mul(n, 2 * dot(d, n)))
                line += " | reflect kr=%s R=%s" % (v3(m["kr"]), v3(r))
                color = add(color, hadamard(m["kr"], self.trace(nid + ".R", "reflected", q, r, depth + 1)))
                traced = True
            if trans:
                # The course's air has index 1.0003 (measured against its renders).
                ni, nt = (m["index"], N_AIR) if leaving else (N_AIR, m["index"])
                eta = ni / nt
                cos_i = -dot(d, n)
                sin2 = eta * eta * (1 - cos_i * cos_i)
                line += " | refract kt=%s n_i=%s n_t=%s cos_i=%s sin2_t=%s" % (v3(m["kt"]), num(ni), num(nt), num(cos_i), num(sin2))
                if sin2 > 1:
                    line += " TIR"
                    tir = True
                else:
                    tdir = norm(add(mul(d, eta), mul(n, eta * cos_i - math.sqrt(1 - sin2))))
                    line += " T=%s" % v3(tdir)
                    color = add(color, hadamard(m["kt"], self.trace(nid + ".T", "refracted", q, tdir, depth + 1)))
                    traced = True
            # Children traced, else TIR (nothing traced because the refraction was TIR).
            end = "traced" if traced or not tir else "total internal reflection"
        self.lines[idx] += line + " | color=%s end=%s" % (v3(color), end)
        return color


def byte(c):
    return int(255 * min(1.0, max(0.0, c)))


def dump(sc, width, px, py, depth=3):
    height = int(width / sc.aspect + 0.5)
    i, j = px, height - 1 - py
    x, y = i / width, j / height
    d = norm(add(add(sc.look, mul(sc.u, x - 0.5)), mul(sc.v, y - 0.5)))
    tr = Tracer(sc, depth)
    c = tr.trace("0", "primary", sc.eye, d, 0)
    out = ["raytree v1",
           "scene %s | pixel %d,%d (course i,j %d,%d) | image %dx%d | depth %d | epsilon course" % (
               sc.name.rsplit("/", 1)[-1], px, py, i, j, width, height, depth)]
    # raystep lists nodes in the order they were started; Tracer appends in that order too.
    out += tr.lines
    out.append("color linear %s rgb8 (%d %d %d)" % ((v3(c),) + tuple(byte(k) for k in c)))
    return out


# --- the scenes, transcribed from scenes/tests/*.ray -----------------------------------------------
def pl(pos, col=(1.0, 1.0, 1.0), abc=(0.0, 0.0, 1.0)):
    return ("point", pos, col, abc)


SCN = "scenes/tests/"
scenes = {}
scenes["miss"] = Scene(SCN + "miss.ray", (0, 0, 0), (0, 0, -1), (0, 1, 0),
                       [Obj("sphere", translate(2, 0, -5), mat(kd=(0.8, 0.3, 0.2)))],
                       [("dir", (0, 0, -1), (1, 1, 1))], (0, 0, 0))
scenes["opaque_shadow"] = Scene(
    SCN + "opaque_shadow.ray", (0, 0, 5), (0, 0, -1), (0, 1, 0),
    [Obj("square", scale(10), mat(ka=(0.2, 0.4, 0.6), kd=(0.8, 0.8, 0.8))),
     Obj("sphere", compose(translate(1.5, 0, 2), scale(0.5)), mat(ka=(0.3, 0.1, 0.1), kd=(0.9, 0.2, 0.2)))],
    [pl((3, 0, 4))], (0.5, 0.5, 0.5))
scenes["transparent_shadow"] = Scene(
    SCN + "transparent_shadow.ray", (0, 0, 5), (0, 0, -1), (0, 1, 0),
    [Obj("square", scale(10), mat(ka=(0.5, 0.5, 0.5), kd=(0.8, 0.8, 0.8), ks=(0.2, 0.2, 0.2), n=10.0)),
     Obj("sphere", compose(translate(1.5, 0, 2), scale(0.5)), mat(kd=(0.1, 0.1, 0.1), kt=(0.5, 0.5, 0.5))),
     Obj("sphere", compose(translate(3.6, 0, 4.8), scale(0.5)), mat(kd=(0.1, 0.1, 0.1), kt=(0.9, 0.8, 0.7)))],
    [pl((6, 0, 8), abc=(1, 0, 0))], (0.2, 0.2, 0.2))
scenes["mirror_chain"] = Scene(
    SCN + "mirror_chain.ray", (0, 0, 0), (1, 0, -1), (0, 1, 0),
    [Obj("box", compose(translate(1.5, 0, 0), scale(1, 20, 40)),
         mat(ka=(0.4, 0.1, 0.1), kd=(0.4, 0.1, 0.1), ks=(0.3, 0.3, 0.3), n=16.0, kr=(0.8, 0.8, 0.8))),
     Obj("box", compose(translate(-1.5, 0, 0), scale(1, 20, 40)),
         mat(ka=(0.1, 0.1, 0.4), kd=(0.1, 0.1, 0.4), ks=(0.3, 0.3, 0.3), n=16.0, kr=(0.6, 0.6, 0.6)))],
    [pl((0, 4, -4), abc=(1, 0, 0))], (0.1, 0.1, 0.1))
scenes["refract_sphere"] = Scene(
    SCN + "refract_sphere.ray", (0, 0, 5), (0, 0, -1), (0, 1, 0),
    [Obj("sphere", translate(0.5, 0, 0),
         mat(ka=(0.1, 0.1, 0.1), kd=(0.1, 0.1, 0.1), ks=(0.6, 0.6, 0.6), n=32.0, kt=(0.9, 0.9, 0.9), index=1.5)),
     Obj("square", compose(translate(0, 0, -3), scale(10)), mat(ka=(0.2, 0.5, 0.2), kd=(0.2, 0.7, 0.3)))],
    [pl((-3, 3, 5), abc=(1, 0, 0))], (0.2, 0.2, 0.2))
scenes["tir_box"] = Scene(
    SCN + "tir_box.ray", (0, 0, 2), (1, 0, -1), (0, 1, 0),
    [Obj("box", compose(translate(2.25, 0, -2), scale(1, 2, 4)),
         mat(ka=(0.1, 0.1, 0.1), kd=(0.1, 0.1, 0.2), ks=(0.5, 0.5, 0.5), n=8.0, kr=(0.1, 0.1, 0.1),
             kt=(0.8, 0.8, 0.8), index=1.5)),
     Obj("square", compose(translate(0, -3, 0), rotate(1, 0, 0, -1.5707963267948966), scale(40)),
         mat(ka=(0.3, 0.3, 0.3), kd=(0.5, 0.5, 0.5)))],
    [pl((0, 3, 3), abc=(1, 0, 0))], (0.2, 0.2, 0.2))
scenes["trimesh_normals"] = Scene(
    SCN + "trimesh_normals.ray", (0, 0, 5), (0, 0, -1), (0, 1, 0),
    [Obj("tri", Affine(), mat(ka=(0.7, 0.7, 0.2), kd=(0.7, 0.7, 0.2), ks=(0.5, 0.5, 0.5), n=20.0),
         tri=(((-1, -1, 0), (1, -1, 0), (0, 1, 0)), ((0.6, 0, 0.8), (0, 0.6, 0.8), (0, 0, 1))))],
    [pl((2, 2, 4), abc=(1, 0, 0))], (0.1, 0.1, 0.1))
scenes["nonuniform_scale"] = Scene(
    SCN + "nonuniform_scale.ray", (0, 0, 5), (0, 0, -1), (0, 1, 0),
    [Obj("sphere", scale(1, 0.25, 1), mat(ka=(0.2, 0.3, 0.8), kd=(0.2, 0.3, 0.8), ks=(0.4, 0.4, 0.4), n=12.0))],
    [("dir", (0, -1, -1), (1, 1, 1))], (0.1, 0.1, 0.1))

# snapshot name -> (scene, width, x, y, depth)
CASES = {
    "miss": ("miss", 20, 10, 9, 3),
    "opaque_shadow": ("opaque_shadow", 20, 10, 9, 3),
    "transparent_shadow": ("transparent_shadow", 20, 10, 9, 3),
    "mirror_chain_depth3": ("mirror_chain", 20, 10, 9, 3),
    "mirror_chain_depth5": ("mirror_chain", 20, 10, 9, 5),
    "refract_sphere": ("refract_sphere", 20, 10, 9, 3),
    "tir_box": ("tir_box", 20, 10, 9, 3),
    "trimesh_normals": ("trimesh_normals", 20, 10, 9, 3),
    "nonuniform_scale": ("nonuniform_scale", 20, 10, 8, 3),
}


def snapshot_body(path):
    with open(path) as f:
        text = f.read()
    # insta: a '---' front matter block, then the body.
    parts = text.split("---\n", 2)
    return parts[2].rstrip("\n").split("\n") if len(parts) == 3 else None


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    bad = 0
    for name, (scn, w, x, y, depth) in CASES.items():
        exp = dump(scenes[scn], w, x, y, depth)
        path = os.path.join(here, "main__tree_snapshots__%s.snap" % name)
        if not os.path.exists(path):
            print("MISSING %s" % path)
            print("\n".join(exp))
            bad += 1
            continue
        got = snapshot_body(path)
        if got == exp:
            print("ok   %s (%d lines)" % (name, len(exp)))
            continue
        bad += 1
        print("DIFF %s" % name)
        for k in range(max(len(got), len(exp))):
            g = got[k] if k < len(got) else "<none>"
            e = exp[k] if k < len(exp) else "<none>"
            if g != e:
                gf, ef = g.split(" "), e.split(" ")
                print("  line %d" % k)
                for a, b in zip(gf, ef):
                    if a != b:
                        print("    snapshot %s | python %s" % (a, b))
                if len(gf) != len(ef):
                    print("    field counts differ: %d vs %d" % (len(gf), len(ef)))
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
