//! The BVH fixture the import and fuzz tests share: a small skeleton walking a circle.

const HIERARCHY: &str = "HIERARCHY
ROOT joint_Root
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Hips
  {
    OFFSET 0 0 0
    CHANNELS 6 Xposition Yposition Zposition Yrotation Xrotation Zrotation
    JOINT Spine
    {
      OFFSET 0 12 0
      CHANNELS 3 Yrotation Xrotation Zrotation
      JOINT Head
      {
        OFFSET 0 30 2
        CHANNELS 3 Zrotation Xrotation Yrotation
        End Site
        {
          OFFSET 0 10 0
        }
      }
    }
    JOINT UpperLeg_L
    {
      OFFSET 9 -5 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      JOINT LowerLeg_L
      {
        OFFSET 0 -42 0
        CHANNELS 3 Zrotation Xrotation Yrotation
        End Site
        {
          OFFSET 0 -40 0
        }
      }
    }
    JOINT UpperLeg_R
    {
      OFFSET -9 -5 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      JOINT LowerLeg_R
      {
        OFFSET 0 -42 0
        CHANNELS 3 Zrotation Xrotation Yrotation
        End Site
        {
          OFFSET 0 -40 0
        }
      }
    }
  }
}
";

/// Hips walk a circle (their yaw comes first, so the sway and tilt leave the heading exact) of radius `radius` cm (a left turn: heading grows), with a swaying spine and swinging legs.
pub fn circle_walk(frames: usize, radius: f32) -> String {
    let mut s = format!("{HIERARCHY}MOTION\nFrames: {frames}\nFrame Time: 0.0333333\n");
    for f in 0..frames {
        let th = f as f32 * 0.03; // radians per frame around the circle
        let (x, z) = (radius * (1.0 - th.cos()), radius * th.sin());
        let heading = th.to_degrees(); // facing along the tangent (sin th, 0, cos th)
        let sway = 5.0 * (f as f32 * 0.3).sin();
        let swing = 25.0 * (f as f32 * 0.3).sin();
        let mut v = vec![0.0f32; 6];
        v.extend([x, 90.0 + 2.0 * (f as f32 * 0.6).sin(), z, heading, 3.0, sway]);
        v.extend([sway, 4.0, -sway]);
        v.extend([2.0, -sway, 1.0]);
        v.extend([0.0, swing, 0.0, 0.0, swing.abs(), 0.0]);
        v.extend([0.0, -swing, 0.0, 0.0, swing.abs(), 0.0]);
        s += &v.iter().map(|x| format!("{x:.6}")).collect::<Vec<_>>().join(" ");
        s += "\n";
    }
    s
}
