"""An exported BVH file read by an independent reader (the bvhio package) against the poses that
generated it (issue 35): hierarchy, channel and frame counts, and world joint positions within 1 mm.

    python scripts/check_bvh_export.py TAKE.bvh POSES.safetensors
(both from `trainer generate --out TAKE.bvh --features POSES.safetensors`). The world positions of
the poses are rebuilt here from their root velocities, as the paper's character integrates them,
with nothing of the project's code, from where the file's frame 0 (the start pose, which the
poses file leaves out) puts the root joint.
"""
import json
import struct
import sys

import bvhio
import glm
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


def main(bvh_path, poses_path):
    tensors, meta = read_safetensors(poses_path)
    names = json.loads(meta['joint_names'])
    rig = json.loads(meta['bvh_rig'])
    frames = tensors['frames']
    joints = len(names)

    bvh = bvhio.readAsBvh(bvh_path)
    assert bvh.FrameCount == len(frames) + 1, (bvh.FrameCount, len(frames))
    file_joints = [j for j, _, _ in bvh.Root.layout()]
    assert [j.Name for j in file_joints] == [j['name'] for j in rig['joints']], 'hierarchy'
    for j, r in zip(file_joints, rig['joints']):
        assert list(j.Channels) == r['channels'], (j.Name, j.Channels)
    print(f'{bvh_path}: {len(file_joints)} joints, {sum(len(j.Channels) for j in file_joints)} channels, '
          f'{bvh.FrameCount} frames: as the training rig')

    root = bvhio.readAsHierarchy(bvh_path)
    by_name = {j.Name: j for j, _, _ in root.layout()}
    # The root joint's own keyframe (its rotation in the file's terms; bvhio's joint rotations are
    # re-based off the rest pose, its positions are not).
    start_key = bvh.Root.Keyframes[0]
    start = np.array(list(start_key.Position)) * rig['scale']
    facing = np.array(list(start_key.Rotation * glm.vec3(rig['forward'])))
    want = world_positions(frames, joints, start[0], start[2], np.arctan2(facing[0], facing[2]))
    worst = 0.0
    for t in range(len(frames)):
        root.loadPose(t + 1)
        got = np.array([list(by_name[n].PositionWorld) for n in names]) * rig['scale']
        worst = max(worst, float(np.abs(got - want[t]).max()))
    print(f'world joint positions, bvhio against the integrated poses: worst {worst * 1000:.4f} mm '
          f'over {len(frames)} frames × {joints} joints (bound {TOLERANCE_M * 1000:.0f} mm)')
    if worst > TOLERANCE_M:
        sys.exit(f'{bvh_path}: joint positions differ by {worst * 1000:.3f} mm')


if __name__ == '__main__':
    main(*sys.argv[1:3])
