#!/usr/bin/env python3
"""The breakfast room through Mitsuba 3, on the converted model and on the original BSDFs.

    python3 scripts/breakfast-room-mitsuba.py OUT [--spp 1024] [--width 320 --height 180]

Needs Mitsuba 3 (`pip install mitsuba`; its scalar_rgb variant) and
../shared/scenes/breakfast_room. Writes under OUT:

- meshes/shapeN.obj: the converted OBJ's `o` blocks, one file each (Mitsuba reads one
  material per OBJ file); shapes.json: each block's material;
- diffuse.xml: the converted model as `manylight bench` renders it (every material the
  MTL's two-sided Lambert, the directional sun of irradiance (20, 19, 17), 5 bounces:
  max_depth 7), camera as in the bench;
- plastic.xml: the same, with the chairs' `WhitePlastic` the original `roughplastic`;
- orig.xml: the same, with every material the original scene's BSDF (Mitsuba 0.6 names
  spelled as Mitsuba 3's); `manylight` reads all three through its Mitsuba importer;
- mask.exr: coverage of the six chair shells (shapes 22, 25, 28, 31, 34, 40);
- m_diffuse.exr, m_plastic.exr, m_orig.exr: Mitsuba 3's path tracer (box filter).

    python3 scripts/breakfast-room-mitsuba.py --compare OUT REF.exr A.exr...

prints, for each image against REF, the relative difference of the mean luminance over
the image, over the chairs and over the rest, and the relative RMSE.
"""
import argparse
import json
import os
import re
import sys
import time
import xml.etree.ElementTree as ET

SHARED = os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', '..', 'shared',
                      'scenes', 'breakfast_room')
CHAIRS = {22, 25, 28, 31, 34, 40}
CAMERA = ('<lookat origin="-0.587317, 2.7623, 9.71429" '
          'target="-0.5742590, 2.6984370, 8.7164168" '
          'up="0.000835626, 0.997958672, -0.063857579"/>')


def split(out):
    """One OBJ per `o` block, indices re-based; returns [(name, material)]."""
    v, vt, vn, blocks = [], [], [], []
    with open(os.path.join(SHARED, 'breakfast_room.obj')) as f:
        for line in f:
            t = line.split()
            if not t:
                continue
            if t[0] == 'v':
                v.append(line)
            elif t[0] == 'vt':
                vt.append(line)
            elif t[0] == 'vn':
                vn.append(line)
            elif t[0] == 'o':
                blocks.append([t[1], None, []])
            elif t[0] == 'usemtl':
                blocks[-1][1] = t[1]
            elif t[0] == 'f':
                blocks[-1][2].append(t[1:])
    os.makedirs(os.path.join(out, 'meshes'), exist_ok=True)
    shapes = []
    for name, mtl, faces in blocks:
        maps = ({}, {}, {})
        tables = (v, vt, vn)
        lines = []
        for face in faces:
            refs = []
            for corner in face:
                parts = corner.split('/') + ['', '']
                idx = []
                for k in range(3):
                    if parts[k] == '':
                        idx.append('')
                        continue
                    i = int(parts[k])
                    i = i - 1 if i > 0 else len(tables[k]) + i
                    maps[k].setdefault(i, len(maps[k]) + 1)
                    idx.append(str(maps[k][i]))
                ref = idx[0]
                if idx[1] or idx[2]:
                    ref += '/' + idx[1]
                if idx[2]:
                    ref += '/' + idx[2]
                refs.append(ref)
            lines.append('f ' + ' '.join(refs) + '\n')
        with open(os.path.join(out, 'meshes', name + '.obj'), 'w') as o:
            for k in range(3):
                for i, _ in sorted(maps[k].items(), key=lambda kv: kv[1]):
                    o.write(tables[k][i])
            o.writelines(lines)
        shapes.append((name, mtl))
    with open(os.path.join(out, 'shapes.json'), 'w') as f:
        json.dump(shapes, f)
    return shapes


def lambert():
    """The MTL's materials as two-sided Mitsuba diffuse BSDFs."""
    out, cur = {}, None
    with open(os.path.join(SHARED, 'breakfast_room.mtl')) as f:
        for line in f:
            t = line.split()
            if not t or t[0].startswith('#'):
                continue
            if t[0] == 'newmtl':
                cur = t[1]
                out[cur] = '<rgb name="reflectance" value="0.5"/>'
            elif t[0] == 'Kd' and cur:
                out[cur] = f'<rgb name="reflectance" value="{", ".join(t[1:4])}"/>'
            elif t[0] == 'map_Kd' and cur:
                path = os.path.join(SHARED, t[1])
                out[cur] = (f'<texture name="reflectance" type="bitmap">'
                            f'<string name="filename" value="{path}"/></texture>')
    return {k: f'<bsdf type="twosided"><bsdf type="diffuse">{r}</bsdf></bsdf>'
            for k, r in out.items()}


def original():
    """The original scene's BSDFs by id, in Mitsuba 3's spelling."""
    root = ET.parse(os.path.join(SHARED, 'orig', 'scene.xml')).getroot()
    rename = {'intIOR': 'int_ior', 'extIOR': 'ext_ior', 'filterType': 'filter_type'}
    out = {}
    for b in root.findall('bsdf'):
        for parent in list(b.iter()):
            for child in list(parent):
                # Mitsuba 3's conductors take no exterior index.
                if child.get('name') == 'extEta':
                    parent.remove(child)
        for e in b.iter():
            n = e.get('name')
            if n:
                e.set('name', rename.get(n) or re.sub(r'(?<=[a-z])([A-Z])',
                                                      lambda m: '_' + m.group(1).lower(), n))
            if e.get('name') == 'filename':
                e.set('value', os.path.join(SHARED, e.get('value')))
            if e.get('name') == 'filter_type' and e.get('value') == 'trilinear':
                e.set('value', 'bilinear')
        key = b.attrib.pop('id')
        out[key] = ET.tostring(b, encoding='unicode').replace('\n', ' ').replace('\t', '')
    return out


def scene(out, shapes, bsdf, w, h, spp, integrator=None, emitter=None):
    s = ['<scene version="3.0.0">',
         integrator or ('<integrator type="path"><integer name="max_depth" value="7"/>'
                        '<integer name="rr_depth" value="100"/></integrator>'),
         '<sensor type="perspective"><float name="fov" value="35.98"/>'
         '<string name="fov_axis" value="y"/>',
         f'<transform name="to_world">{CAMERA}</transform>',
         f'<sampler type="independent"><integer name="sample_count" value="{spp}"/></sampler>',
         f'<film type="hdrfilm"><integer name="width" value="{w}"/>'
         f'<integer name="height" value="{h}"/><rfilter type="box"/>'
         '<string name="pixel_format" value="rgb"/></film></sensor>']
    if emitter is None:
        s.append('<emitter type="directional"><vector name="direction" '
                 'value="-0.88698, -0.288862, -0.360313"/>'
                 '<rgb name="irradiance" value="20, 19, 17"/></emitter>')
    for i, (name, mtl) in enumerate(shapes):
        path = os.path.join(os.path.abspath(out), 'meshes', name + '.obj')
        extra = emitter(i) if emitter else ''
        s.append(f'<shape type="obj"><string name="filename" value="{path}"/>'
                 f'{bsdf(i, mtl)}{extra}</shape>')
    s.append('</scene>')
    return '\n'.join(s) + '\n'


def load(path):
    import mitsuba as mi
    import numpy as np
    b = mi.Bitmap(path).convert(mi.Bitmap.PixelFormat.RGB, mi.Struct.Type.Float32, False)
    return np.array(b)


def compare(out, ref, images):
    import numpy as np
    coverage = load(os.path.join(out, 'mask.exr'))[..., 0]
    chairs, rest = coverage > 0.99, coverage < 0.01
    lum = lambda a: (a * np.array([0.2126, 0.7152, 0.0722])).sum(-1)
    r = load(ref)
    print(f'against {ref}: {chairs.sum()} chair pixels')
    for p in images:
        a = load(p)
        la, lr = lum(a), lum(r)
        rmse = np.sqrt(((a - r) ** 2).sum(-1).mean() / (r ** 2).sum(-1).mean())
        print(f'{os.path.basename(p):32} image {la.mean() / lr.mean() - 1:+.4f}  '
              f'chairs {la[chairs].mean() / lr[chairs].mean() - 1:+.4f}  '
              f'rest {la[rest].mean() / lr[rest].mean() - 1:+.4f}  rel. RMSE {rmse:.4f}')


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('out')
    ap.add_argument('--spp', type=int, default=1024)
    ap.add_argument('--width', type=int, default=320)
    ap.add_argument('--height', type=int, default=180)
    ap.add_argument('--seed', type=int, default=7)
    ap.add_argument('--compare', nargs='+', metavar='EXR')
    a = ap.parse_args()
    import mitsuba as mi
    mi.set_variant('scalar_rgb')
    if a.compare:
        if len(a.compare) < 2:
            sys.exit('--compare needs REF.exr and at least one image')
        compare(a.out, a.compare[0], a.compare[1:])
        return
    if not os.path.isdir(SHARED):
        sys.exit(f'{SHARED} not found')
    shapes = split(a.out)
    diffuse, orig = lambert(), original()
    variants = {
        'diffuse': lambda i, m: diffuse[m],
        'plastic': lambda i, m: orig[m] if m == 'WhitePlastic' else diffuse[m],
        'orig': lambda i, m: orig[m],
    }
    for name, bsdf in variants.items():
        with open(os.path.join(a.out, name + '.xml'), 'w') as f:
            f.write(scene(a.out, shapes, bsdf, a.width, a.height, a.spp))
    # Chair coverage: the shells as unit emitters seen directly, nothing else lit.
    mask = scene(a.out, shapes, lambda i, m: diffuse[m], a.width, a.height, 64,
                 integrator='<integrator type="path"><integer name="max_depth" value="1"/>'
                            '</integrator>',
                 emitter=lambda i: ('<emitter type="area"><rgb name="radiance" value="1"/>'
                                    '</emitter>') if i in CHAIRS else '')
    with open(os.path.join(a.out, 'mask.xml'), 'w') as f:
        f.write(mask)
    for name in ['mask'] + list(variants):
        t = time.time()
        sc = mi.load_file(os.path.join(a.out, name + '.xml'))
        spp = 64 if name == 'mask' else a.spp
        img = mi.render(sc, spp=spp, seed=a.seed)
        target = os.path.join(a.out, name + '.exr' if name == 'mask' else f'm_{name}.exr')
        mi.Bitmap(img).write(target)
        print(f'{target}: {spp} spp in {time.time() - t:.0f} s', flush=True)


if __name__ == '__main__':
    main()
