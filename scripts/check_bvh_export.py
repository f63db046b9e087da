"""An exported BVH file read by an independent reader (the bvhio package) against the poses that
generated it (issue 35): hierarchy, channel and frame counts, and world joint positions within 1 mm.
Where bvhio cannot be installed (no network), the reader is this file's own, written from the BVH
format's description with numpy alone (`--own-reader`).

    python scripts/check_bvh_export.py TAKE.bvh POSES.safetensors
(both from `trainer generate --out TAKE.bvh --features POSES.safetensors`). The world positions of
the poses are rebuilt here from their root velocities, as the paper's character integrates them,
with nothing of the project's code, from where the file's frame 0 (the start pose, which the
poses file leaves out) puts the root joint.
"""
import json
import struct
import sys

import numpy as np

TOLERANCE_M = 1e-3


def read_safetensors(path):
    with open(path, 'rb') as f:
        raw = f.read()
    n = struct.unpack('<Q', raw[:8])[0]
    header = json.loads(raw[8:8 + n])
    body = raw[8 + n:]
    meta = header.pop('__metadata__', {})
    tensors = {}
    for name, t in header.items():
        assert t['dtype'] == 'F32' or name != 'frames', t['dtype']
        a, b = t['data_offsets']
        dtype = {'F32': np.float32, 'I64': np.int64}.get(t['dtype'])
        if dtype is not None:
            tensors[name] = np.frombuffer(body[a:b], dtype=dtype).reshape(t['shape'])
    return tensors, meta


def world_positions(frames, joints, x, z, heading):
    """(T, J, 3) world joint positions, metres: root velocities integrated from the start root, in
    float32 like the character (float64 would drift from it by about a millimetre per 1,000 frames
    20 m from the origin)."""
    f32 = np.float32
    x, z, heading = f32(x), f32(z), f32(heading)
    out = []
    for p in frames:
        dx, dz, dh = p[0], p[1], p[2]
        s, c = np.sin(heading), np.cos(heading)
        # The displacement is in the previous root space: +X left, +Z forward.
        x = f32(x + f32(c * dx + s * dz))
        z = f32(z + f32(-s * dx + c * dz))
        heading = f32((heading + dh + np.pi) % (2 * np.pi) - np.pi)
        s, c = np.sin(heading), np.cos(heading)
        local = p[3:3 + 3 * joints].reshape(joints, 3)
        rot = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]], dtype=f32)
        out.append(local @ rot.T + np.array([x, 0.0, z], dtype=f32))
    return np.array(out)


def own_reader(path):
    """(names, channels per joint, frames, world positions (F, J, 3) in file units, root keyframe
    position and rotation matrix of frame 0) by the BVH format: a joint's OFFSET, replaced axis by
    axis by its position channels, then its rotation channels multiplied in the order written."""
    with open(path) as f:
        head, motion = f.read().split('MOTION', 1)
    toks = head.split()
    names, parents, offsets, channels, stack, i, current = [], [], [], [], [], 0, None
    while i < len(toks):
        t = toks[i]
        if t in ('ROOT', 'JOINT'):
            names.append(toks[i + 1]); parents.append(stack[-1] if stack else -1)
            offsets.append([0.0, 0.0, 0.0]); channels.append([]); current = len(names) - 1; i += 2
        elif t == 'End':
            current = 'end'; i += 2
        elif t == '{':
            stack.append(current); i += 1
        elif t == '}':
            stack.pop(); i += 1
        elif t == 'OFFSET':
            if stack[-1] != 'end':
                offsets[stack[-1]] = [float(v) for v in toks[i + 1:i + 4]]
            i += 4
        elif t == 'CHANNELS':
            n = int(toks[i + 1]); channels[stack[-1]] = toks[i + 2:i + 2 + n]; i += 2 + n
        else:
            i += 1
    lines = motion.strip().split('\n')
    frames = int(lines[0].split(':')[1])
    data = np.array([[float(v) for v in l.split()] for l in lines[2:2 + frames]])

    def axis(a, deg):
        c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
        return {'X': np.array([[1, 0, 0], [0, c, -s], [0, s, c]]), 'Y': np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
                'Z': np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])}[a]

    world = np.zeros((frames, len(names), 3))
    root_rot = None
    for f in range(frames):
        col, rots = 0, []
        for j, ch in enumerate(channels):
            t, r = np.array(offsets[j]), np.eye(3)
            for c in ch:
                v = data[f, col]; col += 1
                if c.endswith('position'):
                    t['XYZ'.index(c[0])] = v
                else:
                    r = r @ axis(c[0], v)
            p = parents[j]
            rots.append(r if p < 0 else rots[p] @ r)
            world[f, j] = t if p < 0 else world[f, p] + rots[p] @ t
            if f == 0 and j == 0:
                root_rot = r
    return names, channels, frames, world, world[0, 0], root_rot


def main(bvh_path, poses_path, own=False):
    tensors, meta = read_safetensors(poses_path)
    names = json.loads(meta['joint_names'])
    rig = json.loads(meta['bvh_rig'])
    frames = tensors['frames']
    joints = len(names)

    if own:
        file_names, file_channels, count, world, start_pos, start_rot = own_reader(bvh_path)
        reader = "this script's own reader"
        facing = start_rot @ np.array(rig['forward'])
        positions = lambda t: world[t + 1][[file_names.index(n) for n in names]]
    else:
        import bvhio
        import glm
        bvh = bvhio.readAsBvh(bvh_path)
        file_joints = [j for j, _, _ in bvh.Root.layout()]
        file_names, file_channels, count = [j.Name for j in file_joints], [list(j.Channels) for j in file_joints], bvh.FrameCount
        reader = 'bvhio'
        # The root joint's own keyframe (its rotation in the file's terms; bvhio's joint rotations
        # are re-based off the rest pose, its positions are not).
        start_key = bvh.Root.Keyframes[0]
        start_pos = np.array(list(start_key.Position))
        facing = np.array(list(start_key.Rotation * glm.vec3(rig['forward'])))
        root = bvhio.readAsHierarchy(bvh_path)
        by_name = {j.Name: j for j, _, _ in root.layout()}

        def positions(t):
            root.loadPose(t + 1)
            return np.array([list(by_name[n].PositionWorld) for n in names])
    assert count == len(frames) + 1, (count, len(frames))
    assert file_names == [j['name'] for j in rig['joints']], 'hierarchy'
    assert file_channels == [j['channels'] for j in rig['joints']], 'channels'
    print(f'{bvh_path}: {len(file_names)} joints, {sum(len(c) for c in file_channels)} channels, '
          f'{count} frames: as the training rig ({reader})')
    start = start_pos * rig['scale']
    want = world_positions(frames, joints, start[0], start[2], np.arctan2(facing[0], facing[2]))
    worst = 0.0
    for t in range(len(frames)):
        got = positions(t) * rig['scale']
        worst = max(worst, float(np.abs(got - want[t]).max()))
    print(f'world joint positions, {reader} against the integrated poses: worst {worst * 1000:.4f} mm '
          f'over {len(frames)} frames × {joints} joints (bound {TOLERANCE_M * 1000:.0f} mm)')
    if worst > TOLERANCE_M:
        sys.exit(f'{bvh_path}: joint positions differ by {worst * 1000:.3f} mm')


if __name__ == '__main__':
    main(sys.argv[1], sys.argv[2], own='--own-reader' in sys.argv[3:])
