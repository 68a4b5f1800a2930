"""Reference images of lfsim scenes from an independent renderer: Blender Cycles.

Reads a small lfsim scene file (a subset of the Mitsuba 3 XML format: the shapes
rectangle, cube and ply; the bsdfs diffuse, dielectric and conductor "none"; area
emitters; a perspective sensor with a box-filtered hdrfilm), builds the same scene
in Blender and renders it with Cycles on the CPU where the two renderers' models
coincide exactly:

  lfsim                                  Cycles
  path (unlimited depth, RR)             every bounce limit 1024, clamping off,
                                         light threshold 0, caustics on,
                                         filter glossy 0, no denoising,
                                         no adaptive sampling, scrambling distance 1
  box rfilter (radius 0.5 px)            Box pixel filter, width 1 px
  diffuse (one-sided, black back)        Diffuse BSDF (roughness 0), mixed with black
                                         on the back (Geometry > Backfacing)
  dielectric int_ior n, ext_ior 1        Glass BSDF, Sharp, IOR n, colour 1
  conductor, material none               Glossy BSDF, Sharp, colour 1
  area emitter, radiance L (one-sided)   Emission, colour x strength = L, front only
  perspective, fov along fov_axis        pinhole camera with the same pose, fov and
                                         sensor fit (Mitsuba's x left, y up, z forward
                                         is Blender's -x, y, -z)
  linear sRGB                            scene-linear Rec.709, 'Standard' view, no look,
                                         exposure 0, float32 OpenEXR

Geometry is converted exactly: rectangles and cubes become the same triangles
lfsim builds (render/src/shapes/rectangle.cpp, cube.cpp), transformed by the same
to_world; ply meshes are read from the same file and shaded flat (the scene must
say face_normals). Spheres must be such meshes: `--write-sphere` writes one.

The reference is rendered as two halves of spp / 2 samples with different seeds.
Written to --out-dir:
  <name>_ref.exr   mean of the two halves (R, G, B float32)
  <name>_std.exr   per-pixel standard deviation estimate of that mean, |a - b| / 2
                   (half float; its square estimates the variance)
  <name>_ref.json  Blender version, samples, seeds and seconds of each half
With --keep-halves also <name>_half0.exr and <name>_half1.exr.

Usage:
  blender -b --factory-startup -P scripts/reference/cycles_reference.py -- \
      --scene tests/data/reference/cbox.xml --spp 8192 --threads 2 --out-dir tests/data/reference
  blender -b --factory-startup -P scripts/reference/cycles_reference.py -- \
      --write-sphere tests/data/reference/sphere.ply --subdivisions 4
  # timing only (one render, no outputs kept; Blender prints the render time):
  blender -b --factory-startup -P scripts/reference/cycles_reference.py -- \
      --scene scenes/data/cornellbox.xml --allow-gaussian --spp 64 --threads 2 --time-only
  # lfsim against Cycles, at equal samples and at equal noise:
  scripts/reference/speed_vs_cycles.sh --spp 64 --runs 3
"""

import argparse
import json
import math
import os
import re
import struct
import sys
import time
import xml.etree.ElementTree as ET

import bpy
import numpy as np


class SceneError(Exception):
    pass


# ---------------------------------------------------------------------------
# Matrices (4 x 4 row-major nested lists of floats, double precision)

def mat_mul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(4)) for j in range(4)] for i in range(4)]


def identity():
    return [[1.0 if i == j else 0.0 for j in range(4)] for i in range(4)]


def transform_point(m, p):
    return [m[i][0] * p[0] + m[i][1] * p[1] + m[i][2] * p[2] + m[i][3] for i in range(3)]


def normalize(v):
    n = math.sqrt(sum(c * c for c in v))
    if n == 0:
        raise SceneError("zero vector")
    return [c / n for c in v]


def cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


# ---------------------------------------------------------------------------
# The lfsim scene subset

NUMBER = re.compile(r"^\s*[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?\s*$")


class Parser:
    def __init__(self, path):
        self.path = os.path.abspath(path)
        self.folder = os.path.dirname(self.path)
        self.defaults = {}
        self.ids = {}

    def fail(self, elem, what):
        desc = " ".join(f'{k}="{elem.attrib[k]}"' for k in ("type", "id", "name") if k in elem.attrib)
        raise SceneError(f"{self.path}: <{elem.tag}{' ' + desc if desc else ''}>: {what}")

    def attr(self, elem, name, required=True):
        if name not in elem.attrib:
            if required:
                self.fail(elem, f"missing attribute '{name}'")
            return None
        value = elem.attrib[name]
        return re.sub(r"\$([A-Za-z_][A-Za-z0-9_]*)",
                      lambda m: self.defaults.get(m.group(1), m.group(0)), value)

    def numbers(self, elem, text, count=None):
        parts = [p for p in re.split(r"[,\s]+", text.strip()) if p != ""]
        for p in parts:
            if not NUMBER.match(p):
                self.fail(elem, f"'{text}' is not a list of numbers")
        vals = [float(p) for p in parts]
        if count is not None and len(vals) not in count:
            self.fail(elem, f"expected {count} numbers, got '{text}'")
        return vals

    def xyz(self, elem, missing):
        if "value" in elem.attrib:
            v = self.numbers(elem, self.attr(elem, "value"), (1, 3))
            return v * 3 if len(v) == 1 else v
        return [float(self.attr(elem, c, False) or missing) for c in "xyz"]

    def transform(self, elem):
        m = identity()
        for op in elem:
            if op.tag == "translate":
                t = self.xyz(op, 0.0)
                o = identity()
                for i in range(3):
                    o[i][3] = t[i]
            elif op.tag == "scale":
                s = self.xyz(op, 1.0)
                o = identity()
                for i in range(3):
                    o[i][i] = s[i]
            elif op.tag == "rotate":
                a = normalize(self.xyz(op, 0.0))
                ang = math.radians(float(self.attr(op, "angle")))
                c, s = math.cos(ang), math.sin(ang)
                x, y, z = a
                # Rodrigues: right-handed rotation about the unit axis a.
                r = [[c + x * x * (1 - c), x * y * (1 - c) - z * s, x * z * (1 - c) + y * s],
                     [y * x * (1 - c) + z * s, c + y * y * (1 - c), y * z * (1 - c) - x * s],
                     [z * x * (1 - c) - y * s, z * y * (1 - c) + x * s, c + z * z * (1 - c)]]
                o = identity()
                for i in range(3):
                    for j in range(3):
                        o[i][j] = r[i][j]
            elif op.tag == "matrix":
                v = self.numbers(op, self.attr(op, "value"), (9, 16))
                o = identity()
                if len(v) == 16:
                    o = [v[4 * i:4 * i + 4] for i in range(4)]
                else:
                    for i in range(3):
                        for j in range(3):
                            o[i][j] = v[3 * i + j]
            elif op.tag == "lookat":
                org = self.numbers(op, self.attr(op, "origin"), (3,))
                tgt = self.numbers(op, self.attr(op, "target"), (3,))
                up = self.numbers(op, self.attr(op, "up"), (3,))
                d = normalize([tgt[i] - org[i] for i in range(3)])
                left = normalize(cross(up, d))
                new_up = cross(d, left)
                o = [[left[i], new_up[i], d[i], org[i]] for i in range(3)] + [[0.0, 0.0, 0.0, 1.0]]
            else:
                self.fail(op, "unsupported transform operation")
            m = mat_mul(o, m)
        return m

    def params(self, elem, allowed_objects=()):
        """Values of an object (name -> value) and its nested objects."""
        values, children = {}, []
        for c in elem:
            if c.tag in ("float", "integer"):
                values[self.attr(c, "name")] = float(self.numbers(c, self.attr(c, "value"), (1,))[0])
            elif c.tag == "boolean":
                v = self.attr(c, "value")
                if v not in ("true", "false"):
                    self.fail(c, "boolean must be true or false")
                values[self.attr(c, "name")] = v == "true"
            elif c.tag == "string":
                values[self.attr(c, "name")] = self.attr(c, "value")
            elif c.tag == "rgb":
                v = self.numbers(c, self.attr(c, "value"), (1, 3))
                values[self.attr(c, "name")] = v * 3 if len(v) == 1 else v
            elif c.tag == "transform":
                values[self.attr(c, "name")] = self.transform(c)
            elif c.tag == "ref":
                rid = self.attr(c, "id")
                if rid not in self.ids:
                    self.fail(c, f"unknown id '{rid}'")
                children.append(self.ids[rid])
            elif c.tag in allowed_objects:
                children.append(self.object(c))
            else:
                self.fail(c, f"not supported inside <{elem.tag}> by the Cycles conversion")
        return values, children

    def object(self, elem):
        kind, typ = elem.tag, self.attr(elem, "type")
        allowed = {"shape": ("bsdf", "emitter"), "sensor": ("film", "sampler"), "film": ("rfilter",)}
        values, children = self.params(elem, allowed.get(kind, ()))
        obj = {"kind": kind, "type": typ, "values": values, "children": children, "elem": elem}
        if "id" in elem.attrib:
            self.ids[elem.attrib["id"]] = obj
        return obj

    def parse(self):
        root = ET.parse(self.path).getroot()
        if root.tag != "scene":
            raise SceneError(f"{self.path}: the root must be <scene>")
        objects = []
        for c in root:
            if c.tag == "default":
                self.defaults[self.attr(c, "name")] = self.attr(c, "value")
            elif c.tag in ("integrator", "sensor", "bsdf", "shape"):
                objects.append(self.object(c))
            else:
                self.fail(c, "not supported by the Cycles conversion")
        return objects


def unit_square():
    return ([(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0)], [(0, 1, 2), (0, 2, 3)])


def unit_cube():
    # The triangles of render/src/shapes/cube.cpp, in its order and winding.
    pos, tris = [], []
    uvs = [(0, 0), (1, 0), (1, 1), (0, 1)]
    for axis in range(3):
        for sign in (-1, 1):
            a1, a2 = (axis + 1) % 3, (axis + 2) % 3
            base = len(pos)
            for u, v in uvs:
                p = [0.0, 0.0, 0.0]
                p[axis], p[a1], p[a2] = sign, 2 * u - 1, 2 * v - 1
                pos.append(tuple(p))
            if sign > 0:
                tris += [(base, base + 1, base + 2), (base, base + 2, base + 3)]
            else:
                tris += [(base, base + 2, base + 1), (base, base + 3, base + 2)]
    return pos, tris


def read_ply(path):
    """The binary little-endian or ASCII PLY files --write-sphere writes: float x y z,
    list uchar int vertex_indices (triangles)."""
    with open(path, "rb") as f:
        data = f.read()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode("ascii").splitlines()
    nv = nf = 0
    fmt = None
    for line in header:
        w = line.split()
        if w[:1] == ["format"]:
            fmt = w[1]
        if w[:2] == ["element", "vertex"]:
            nv = int(w[2])
        if w[:2] == ["element", "face"]:
            nf = int(w[2])
    if fmt != "binary_little_endian":
        raise SceneError(f"{path}: only the binary_little_endian PLY of --write-sphere is read")
    verts = np.frombuffer(data, dtype="<f4", count=3 * nv, offset=end).reshape(nv, 3)
    off = end + 12 * nv
    face = np.frombuffer(data, dtype=np.dtype([("n", "u1"), ("i", "<i4", 3)]), count=nf, offset=off)
    if not (face["n"] == 3).all():
        raise SceneError(f"{path}: faces must be triangles")
    return [tuple(map(float, v)) for v in verts], [tuple(map(int, t)) for t in face["i"]]


def write_sphere(path, subdivisions):
    """Unit icosphere (radius 1 at the vertices), outward counter-clockwise triangles."""
    t = (1 + math.sqrt(5)) / 2
    v = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t), (0, -1, -t), (0, 1, -t),
         (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    v = [tuple(normalize(p)) for p in v]
    f = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4), (11, 10, 2),
         (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9), (4, 9, 5), (2, 4, 11),
         (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    for _ in range(subdivisions):
        cache, nf = {}, []

        def mid(a, b):
            key = (min(a, b), max(a, b))
            if key not in cache:
                cache[key] = len(v)
                v.append(tuple(normalize([(v[a][i] + v[b][i]) / 2 for i in range(3)])))
            return cache[key]
        for a, b, c in f:
            ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
            nf += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        f = nf
    with open(path, "wb") as out:
        out.write((f"ply\nformat binary_little_endian 1.0\ncomment unit icosphere, {subdivisions} subdivisions, "
                   f"written by scripts/reference/cycles_reference.py\nelement vertex {len(v)}\n"
                   "property float x\nproperty float y\nproperty float z\n"
                   f"element face {len(f)}\nproperty list uchar int vertex_indices\nend_header\n").encode("ascii"))
        for p in v:
            out.write(struct.pack("<3f", *p))
        for tri in f:
            out.write(struct.pack("<B3i", 3, *tri))
    print(f"wrote {path}: {len(v)} vertices, {len(f)} triangles")


# ---------------------------------------------------------------------------
# Blender scene

def clear_blender():
    bpy.ops.wm.read_factory_settings(use_empty=True)


def black_back(nodes, links, front_socket, out):
    """Mitsuba's one-sided surfaces: the back side absorbs and does not emit."""
    geo = nodes.new("ShaderNodeNewGeometry")
    black = nodes.new("ShaderNodeBsdfDiffuse")
    black.inputs["Color"].default_value = (0, 0, 0, 1)
    mix = nodes.new("ShaderNodeMixShader")
    links.new(geo.outputs["Backfacing"], mix.inputs["Fac"])
    links.new(front_socket, mix.inputs[1])
    links.new(black.outputs["BSDF"], mix.inputs[2])
    links.new(mix.outputs["Shader"], out.inputs["Surface"])


def make_material(parser, bsdf, emitter, name):
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    mat.cycles.sample_as_light = emitter is not None
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    nodes.clear()
    out = nodes.new("ShaderNodeOutputMaterial")
    typ = bsdf["type"] if bsdf else "diffuse"
    vals = bsdf["values"] if bsdf else {}
    one_sided = True
    if typ == "diffuse":
        unknown = set(vals) - {"reflectance"}
        r = vals.get("reflectance", [0.5] * 3)
        node = nodes.new("ShaderNodeBsdfDiffuse")
        node.inputs["Color"].default_value = (*r, 1)
        node.inputs["Roughness"].default_value = 0.0
        surf = node.outputs["BSDF"]
    elif typ == "dielectric":
        unknown = set(vals) - {"int_ior", "ext_ior"}
        if not isinstance(vals.get("int_ior"), float) or vals.get("ext_ior") != 1.0:
            parser.fail(bsdf["elem"], "the conversion needs a numeric int_ior and ext_ior 1")
        node = nodes.new("ShaderNodeBsdfGlass")
        node.distribution = "SHARP"
        node.inputs["Color"].default_value = (1, 1, 1, 1)
        node.inputs["IOR"].default_value = vals["int_ior"]
        surf = node.outputs["BSDF"]
        one_sided = False
    elif typ == "conductor":
        unknown = set(vals) - {"material"}
        if vals.get("material", "none") != "none":
            parser.fail(bsdf["elem"], "only the perfect mirror (material none) is converted")
        node = nodes.new("ShaderNodeBsdfGlossy")
        node.distribution = "SHARP"
        node.inputs["Color"].default_value = (1, 1, 1, 1)
        surf = node.outputs["BSDF"]
    else:
        parser.fail(bsdf["elem"], f"bsdf '{typ}' is not converted")
    if unknown:
        parser.fail(bsdf["elem"], f"parameters {sorted(unknown)} are not converted")
    if emitter is not None:
        if set(emitter["values"]) != {"radiance"}:
            parser.fail(emitter["elem"], "an area emitter needs exactly its radiance")
        L = emitter["values"]["radiance"]
        strength = max(L)
        em = nodes.new("ShaderNodeEmission")
        em.inputs["Color"].default_value = (*[c / strength for c in L], 1) if strength > 0 else (0, 0, 0, 1)
        em.inputs["Strength"].default_value = strength
        add = nodes.new("ShaderNodeAddShader")
        links.new(surf, add.inputs[0])
        links.new(em.outputs["Emission"], add.inputs[1])
        surf = add.outputs["Shader"]
    if one_sided:
        black_back(nodes, links, surf, out)
    else:
        links.new(surf, out.inputs["Surface"])
    return mat


def add_mesh(name, positions, triangles, mat):
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(positions, [], triangles)
    mesh.validate(clean_customdata=False)
    for poly in mesh.polygons:
        poly.use_smooth = False
    mesh.materials.append(mat)
    obj = bpy.data.objects.new(name, mesh)
    obj.cycles.shadow_terminator_geometry_offset = 0.0
    obj.cycles.shadow_terminator_offset = 0.0
    bpy.context.scene.collection.objects.link(obj)
    return obj


def build(parser, objects, allow_gaussian):
    scene = bpy.context.scene
    info = {"width": None, "height": None}
    for k, obj in enumerate(objects):
        if obj["kind"] == "integrator":
            if obj["type"] != "path" or obj["values"].get("max_depth", -1) != -1:
                parser.fail(obj["elem"], "the conversion matches path with unlimited depth only")
        elif obj["kind"] == "sensor":
            if obj["type"] != "perspective":
                parser.fail(obj["elem"], "only the perspective sensor is converted")
            v = obj["values"]
            film = [c for c in obj["children"] if c["kind"] == "film"]
            if len(film) != 1:
                parser.fail(obj["elem"], "expected one film")
            fv = film[0]["values"]
            W, H = int(fv.get("width", 768)), int(fv.get("height", 576))
            rf = [c for c in film[0]["children"] if c["kind"] == "rfilter"]
            rtype = rf[0]["type"] if rf else "gaussian"
            if rtype != "box" and not allow_gaussian:
                parser.fail(film[0]["elem"], f"rfilter '{rtype}': only box matches Cycles exactly")
            info.update(width=W, height=H, rfilter=rtype)
            fov = v.get("fov", 39.3077)
            axis = v.get("fov_axis", "x")
            if axis == "smaller":
                axis = "x" if W <= H else "y"
            if axis == "larger":
                axis = "x" if W >= H else "y"
            if axis not in ("x", "y"):
                parser.fail(obj["elem"], f"fov_axis '{axis}' is not converted")
            cam_data = bpy.data.cameras.new("camera")
            cam_data.type = "PERSP"
            cam_data.sensor_fit = "HORIZONTAL" if axis == "x" else "VERTICAL"
            # The fov spans the film's full width (height), edge to edge, as Mitsuba's.
            cam_data.sensor_width = cam_data.sensor_height = 36.0
            cam_data.lens = 18.0 / math.tan(math.radians(fov) / 2)
            cam_data.shift_x = cam_data.shift_y = 0.0
            cam_data.clip_start = v.get("near_clip", 0.01)
            cam_data.clip_end = v.get("far_clip", 10000.0)
            cam = bpy.data.objects.new("camera", cam_data)
            # Mitsuba's camera axes (x left, y up, z forward) are Blender's (-x, y, -z).
            m = mat_mul(v.get("to_world", identity()),
                        [[-1, 0, 0, 0], [0, 1, 0, 0], [0, 0, -1, 0], [0, 0, 0, 1]])
            from mathutils import Matrix
            cam.matrix_world = Matrix(m)
            scene.collection.objects.link(cam)
            scene.camera = cam
            info["fov"] = fov
            info["fov_axis"] = axis
        elif obj["kind"] == "shape":
            v = obj["values"]
            bsdfs = [c for c in obj["children"] if c["kind"] == "bsdf"]
            ems = [c for c in obj["children"] if c["kind"] == "emitter"]
            if len(bsdfs) > 1 or len(ems) > 1 or (ems and ems[0]["type"] != "area"):
                parser.fail(obj["elem"], "expected at most one bsdf and one area emitter")
            if obj["type"] == "rectangle":
                pos, tris = unit_square()
                allowed = {"to_world"}
            elif obj["type"] == "cube":
                pos, tris = unit_cube()
                allowed = {"to_world"}
            elif obj["type"] == "ply":
                if v.get("face_normals") is not True:
                    parser.fail(obj["elem"], "a ply must be shaded flat (face_normals true) in both renderers")
                pos, tris = read_ply(os.path.join(parser.folder, v["filename"]))
                allowed = {"to_world", "filename", "face_normals"}
            else:
                parser.fail(obj["elem"], f"shape '{obj['type']}' is not converted (use a ply mesh)")
            if set(v) - allowed:
                parser.fail(obj["elem"], f"parameters {sorted(set(v) - allowed)} are not converted")
            m = v.get("to_world", identity())
            world = [tuple(transform_point(m, p)) for p in pos]
            name = obj["elem"].attrib.get("id", f"shape{k}")
            mat = make_material(parser, bsdfs[0] if bsdfs else None, ems[0] if ems else None, name)
            add_mesh(name, world, tris, mat)
    if info["width"] is None:
        raise SceneError(f"{parser.path}: no sensor")
    return info


def configure(width, height, spp, threads, rfilter):
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    c = scene.cycles
    c.device = "CPU"
    c.samples = spp
    c.use_adaptive_sampling = False
    c.use_denoising = False
    for vl in scene.view_layers:
        vl.cycles.use_denoising = False
    c.sample_clamp_direct = 0.0
    c.sample_clamp_indirect = 0.0
    c.light_sampling_threshold = 0.0
    c.caustics_reflective = True
    c.caustics_refractive = True
    c.blur_glossy = 0.0
    for b in ("max_bounces", "diffuse_bounces", "glossy_bounces", "transmission_bounces", "volume_bounces",
              "transparent_max_bounces"):
        setattr(c, b, 1024)
    c.min_light_bounces = 0
    c.min_transparent_bounces = 0
    c.sampling_pattern = "PROGRESSIVE_MULTI_JITTER"
    c.auto_scrambling_distance = False
    c.scrambling_distance = 1.0
    c.use_animated_seed = False
    c.time_limit = 0.0
    c.film_exposure = 1.0
    if rfilter == "box":
        c.pixel_filter_type = "BOX"
        c.filter_width = 1.0
    else:
        # Timing runs of scenes with lfsim's default gaussian (stddev 0.5 px, cut at
        # 2 px). Cycles' Gaussian is exp(-2 (6 v / width)^2), stddev width / 12, cut at
        # width / 2: width 6 px has the same stddev (cut at 3 px, where it is 1.5e-8),
        # close to but not the same filter. Both renderers importance-sample the filter.
        c.pixel_filter_type = "GAUSSIAN"
        c.filter_width = 6.0
    r = scene.render
    r.resolution_x, r.resolution_y, r.resolution_percentage = width, height, 100
    r.pixel_aspect_x = r.pixel_aspect_y = 1.0
    r.film_transparent = False
    r.use_border = False
    r.threads_mode = "FIXED"
    r.threads = threads
    r.image_settings.file_format = "OPEN_EXR"
    r.image_settings.color_mode = "RGB"
    r.image_settings.color_depth = "32"
    r.image_settings.exr_codec = "ZIP"
    scene.display_settings.display_device = "sRGB"
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.view_settings.exposure = 0.0
    scene.view_settings.gamma = 1.0
    scene.view_settings.use_curve_mapping = False
    world = bpy.data.worlds.new("black")
    world.use_nodes = True
    bg = world.node_tree.nodes.get("Background")
    bg.inputs["Color"].default_value = (0, 0, 0, 1)
    bg.inputs["Strength"].default_value = 0.0
    scene.world = world


def render_to(path, seed):
    scene = bpy.context.scene
    scene.cycles.seed = seed
    scene.render.filepath = path
    t0 = time.perf_counter()
    bpy.ops.render.render(write_still=True)
    return time.perf_counter() - t0


def load_rgb(path):
    img = bpy.data.images.load(path, check_existing=False)
    w, h = img.size
    px = np.empty(w * h * 4, dtype=np.float32)
    img.pixels.foreach_get(px)
    bpy.data.images.remove(img)
    return px.reshape(h, w, 4)[:, :, :3].astype(np.float64)  # rows bottom-up (Blender's order)


def save_rgb(path, rgb, half=False):
    """float32 EXR, or half-float (11 bits: enough for a deviation estimate)."""
    settings = bpy.context.scene.render.image_settings
    settings.color_depth = "16" if half else "32"
    h, w, _ = rgb.shape
    img = bpy.data.images.new(os.path.basename(path), w, h, alpha=False, float_buffer=True)
    img.colorspace_settings.name = "Linear"
    px = np.ones((h, w, 4), dtype=np.float32)
    px[:, :, :3] = rgb
    img.pixels.foreach_set(px.ravel())
    img.filepath_raw = path
    img.file_format = "OPEN_EXR"
    img.save_render(path, scene=bpy.context.scene)
    bpy.data.images.remove(img)
    settings.color_depth = "32"
    back = load_rgb(path)
    want = rgb.astype(np.float32)
    # Half float: within one unit in the last place (Blender's rounding), 2^-10 relative.
    tol = np.abs(want) * 2.0 ** -10 + 2.0 ** -24 if half else 0.0
    err = np.max(np.abs(back - want) - tol)
    if err > 0:
        raise RuntimeError(f"{path}: the EXR does not read back as written (max error {err})")


def main():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    ap = argparse.ArgumentParser(prog="cycles_reference.py")
    ap.add_argument("--scene", help="lfsim scene file")
    ap.add_argument("--name", help="output name (default: the scene file's stem)")
    ap.add_argument("--spp", type=int, default=8192, help="total samples per pixel (two halves)")
    ap.add_argument("--seed", type=int, default=1, help="seeds of the halves: seed and seed + 1")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--res", type=int, help="override the film size (square)")
    ap.add_argument("--out-dir", default=".")
    ap.add_argument("--keep-halves", action="store_true")
    ap.add_argument("--time-only", action="store_true", help="one render of --spp samples, output discarded")
    ap.add_argument("--allow-gaussian", action="store_true",
                    help="accept lfsim's gaussian rfilter (approximated by Cycles' Gaussian; timing only)")
    ap.add_argument("--write-sphere", help="write a unit icosphere PLY here and exit")
    ap.add_argument("--subdivisions", type=int, default=4)
    a = ap.parse_args(argv)
    if a.write_sphere:
        write_sphere(a.write_sphere, a.subdivisions)
        return
    if not a.scene:
        ap.error("--scene or --write-sphere is required")
    parser = Parser(a.scene)
    objects = parser.parse()
    clear_blender()
    info = build(parser, objects, a.allow_gaussian or a.time_only)
    W, H = (a.res, a.res) if a.res else (info["width"], info["height"])
    configure(W, H, a.spp if a.time_only else a.spp // 2, a.threads, info["rfilter"])
    name = a.name or os.path.splitext(os.path.basename(a.scene))[0]
    os.makedirs(a.out_dir, exist_ok=True)
    if a.time_only:
        tmp = os.path.join(a.out_dir, f"{name}_timing.exr")
        sec = render_to(tmp, a.seed)
        os.remove(tmp)
        print(f"cycles_reference: {name} {W}x{H} {a.spp} spp, {a.threads} threads: {sec:.2f} s "
              "(render operator, including scene sync)")
        return
    halves, seconds = [], []
    for k in range(2):
        path = os.path.join(a.out_dir, f"{name}_half{k}.exr")
        seconds.append(render_to(path, a.seed + k))
        halves.append(load_rgb(path))
        if not a.keep_halves:
            os.remove(path)
    mean = 0.5 * (halves[0] + halves[1])
    # Per-pixel standard deviation of the mean: Var((a + b) / 2) = Var(a) / 2, and
    # E[(a - b)^2] = 2 Var(a), so ((a - b) / 2)^2 estimates it (one degree of freedom a
    # pixel; a test pools a block's pixels). Stored as a deviation: variances of
    # converged pixels fall below half-float's normal range.
    std = 0.5 * np.abs(halves[0] - halves[1])
    save_rgb(os.path.join(a.out_dir, f"{name}_ref.exr"), mean)
    save_rgb(os.path.join(a.out_dir, f"{name}_std.exr"), std, half=True)
    meta = {"renderer": f"Blender {bpy.app.version_string} Cycles (CPU)", "scene": os.path.basename(a.scene),
            "width": W, "height": H, "spp_total": 2 * (a.spp // 2), "spp_per_half": a.spp // 2,
            "seeds": [a.seed, a.seed + 1], "threads": a.threads, "seconds_per_half": [round(s, 2) for s in seconds],
            "sampling_pattern": bpy.context.scene.cycles.sampling_pattern,
            "files": {"mean": f"{name}_ref.exr", "std_of_mean": f"{name}_std.exr"}}
    with open(os.path.join(a.out_dir, f"{name}_ref.json"), "w") as f:
        json.dump(meta, f, indent=2)
        f.write("\n")
    print(f"cycles_reference: {name} {W}x{H}, {2 * (a.spp // 2)} spp in two halves, "
          f"{sum(seconds):.1f} s; mean pixel {mean.mean(axis=(0, 1))}")


if __name__ == "__main__":
    try:
        main()
    except SceneError as e:
        print(f"cycles_reference: error: {e}", file=sys.stderr)
        sys.exit(2)
