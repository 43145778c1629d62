// The Unity package outside Unity, under Mono: the coordinate conversion of Imucap.Coordinates gives the Unity
// quaternions that a known rotation about our x, y and z axes must give, and the Humanoid sample (compiled against
// the UnityEngine stand-in, Tests~/UnityEngine.cs) maps every one of our 47 nodes onto the right Humanoid bone.
// The stand-in's arithmetic is pinned to Unity's documented behaviour first.

using System;
using System.Reflection;
using Imucap;
using UnityEngine;

static class UnitySampleTest
{
    static int failures = 0;

    static void Check(bool condition, string what)
    {
        if (condition) return;
        Console.Error.WriteLine("FAILED: " + what);
        ++failures;
    }

    static bool Near(Vector3 a, Vector3 b) { return Vector3.Distance(a, b) < 1e-5f; }

    /// <summary>Component by component (not up to sign): the sample builds Unity's Quaternion from these.</summary>
    static bool Same(Quaternion a, Quaternion b)
    {
        return Math.Abs(a.x - b.x) < 1e-6f && Math.Abs(a.y - b.y) < 1e-6f && Math.Abs(a.z - b.z) < 1e-6f &&
               Math.Abs(a.w - b.w) < 1e-6f;
    }

    static Quaternion ToUnity(Quat q) { return new Quaternion(q.X, q.Y, q.Z, q.W); }  // as the sample does
    static Vector3 ToUnity(Vec3 v) { return new Vector3(v.X, v.Y, v.Z); }

    /// <summary>Our rotation of `angleDeg` about one of our axes (right-handed: counter-clockwise seen from its tip).</summary>
    static Quat About(Vec3 axis, double angleDeg)
    {
        double half = angleDeg * Math.PI / 360.0;
        float s = (float)Math.Sin(half);
        return new Quat((float)Math.Cos(half), axis.X * s, axis.Y * s, axis.Z * s);
    }

    /// <summary>Our v rotated by q (q v q^-1).</summary>
    static Vec3 Rotate(Quat q, Vec3 v)
    {
        Quat r = q * new Quat(0f, v.X, v.Y, v.Z) * new Quat(q.W, -q.X, -q.Y, -q.Z);
        return new Vec3(r.X, r.Y, r.Z);
    }

    static Quat RandomRotation(Random random)
    {
        var q = new Quat((float)random.NextDouble() - 0.5f, (float)random.NextDouble() - 0.5f,
                         (float)random.NextDouble() - 0.5f, (float)random.NextDouble() - 0.5f);
        float n = (float)Math.Sqrt(q.W * q.W + q.X * q.X + q.Y * q.Y + q.Z * q.Z);
        return new Quat(q.W / n, q.X / n, q.Y / n, q.Z / n);
    }

    // Unity's documented conventions, which the stand-in must reproduce before it can judge anything: a positive
    // turn about up takes forward to right (a clockwise yaw seen from above), about right takes forward down, about
    // forward takes right up.
    static void StandIn()
    {
        Check(Near(Quaternion.AngleAxis(90f, Vector3.up) * Vector3.forward, Vector3.right), "yaw +90: forward -> right");
        Check(Near(Quaternion.AngleAxis(90f, Vector3.right) * Vector3.forward, Vector3.down), "pitch +90: forward -> down");
        Check(Near(Quaternion.AngleAxis(90f, Vector3.forward) * Vector3.right, Vector3.up), "roll +90: right -> up");
        Quaternion a = Quaternion.AngleAxis(90f, Vector3.up), b = Quaternion.AngleAxis(90f, Vector3.right);
        Check(Near((a * b) * Vector3.forward, a * (b * Vector3.forward)), "a * b applies b first");
        Check(Near(Quaternion.Inverse(a) * (a * Vector3.forward), Vector3.forward), "Inverse undoes");
        var t = new Transform();
        t.position = new Vector3(1f, 2f, 3f);
        t.rotation = a;
        Check(Near(t.InverseTransformPoint(t.TransformPoint(new Vector3(0.5f, -1f, 2f))), new Vector3(0.5f, -1f, 2f)),
              "InverseTransformPoint undoes TransformPoint");
    }

    // Our world: x east, y north, z up (right-handed). Unity's here: +x east, +y up, +z north (left-handed).
    static void Conversion()
    {
        var east = new Vec3(1f, 0f, 0f);
        var north = new Vec3(0f, 1f, 0f);
        var up = new Vec3(0f, 0f, 1f);
        Check(Near(ToUnity(Coordinates.Position(east)), Vector3.right), "east is Unity's +x");
        Check(Near(ToUnity(Coordinates.Position(north)), Vector3.forward), "north is Unity's +z");
        Check(Near(ToUnity(Coordinates.Position(up)), Vector3.up), "up is Unity's +y");

        foreach (float angle in new float[] { 30f, 90f, 135f, -60f })
        {
            // A right-handed turn about one of our axes is the opposite turn about the matching Unity axis:
            // Unity's positive turns are clockwise seen from the axis' tip.
            Check(Same(ToUnity(Coordinates.Rotation(About(east, angle))), Quaternion.AngleAxis(-angle, Vector3.right)),
                  angle + " deg about our x (east) -> " + (-angle) + " deg about Unity x: " +
                  ToUnity(Coordinates.Rotation(About(east, angle))));
            Check(Same(ToUnity(Coordinates.Rotation(About(north, angle))), Quaternion.AngleAxis(-angle, Vector3.forward)),
                  angle + " deg about our y (north) -> " + (-angle) + " deg about Unity z: " +
                  ToUnity(Coordinates.Rotation(About(north, angle))));
            Check(Same(ToUnity(Coordinates.Rotation(About(up, angle))), Quaternion.AngleAxis(-angle, Vector3.up)),
                  angle + " deg about our z (up) -> " + (-angle) + " deg about Unity y: " +
                  ToUnity(Coordinates.Rotation(About(up, angle))));
        }
        // The same turns seen on the axes: +90 about up takes east to north, about east takes north up, about
        // north takes up east.
        Check(Near(ToUnity(Coordinates.Rotation(About(up, 90))) * Vector3.right, Vector3.forward), "up +90: east -> north");
        Check(Near(ToUnity(Coordinates.Rotation(About(east, 90))) * Vector3.forward, Vector3.up), "east +90: north -> up");
        Check(Near(ToUnity(Coordinates.Rotation(About(north, 90))) * Vector3.up, Vector3.right), "north +90: up -> east");

        // Any rotation: converting then rotating equals rotating then converting.
        var random = new Random(19);
        for (int k = 0; k < 200; ++k)
        {
            Quat q = RandomRotation(random);
            var v = new Vec3((float)random.NextDouble() - 0.5f, (float)random.NextDouble() - 0.5f,
                             (float)random.NextDouble() - 0.5f);
            Check(Near(ToUnity(Coordinates.Rotation(q)) * ToUnity(Coordinates.Position(v)),
                       ToUnity(Coordinates.Position(Rotate(q, v)))), "rotation and position agree, case " + k);
        }
    }

    // A segment's frame is x forward, y left, z up; an avatar's T-pose faces Unity's +z with left -x and up +y.
    static void SegmentRotation()
    {
        float h = (float)Math.Sqrt(0.5);
        Check(Same(ToUnity(Coordinates.SegmentRotation(new Quat(h, 0f, 0f, h))), Quaternion.identity),
              "T-pose facing north -> the avatar's rest (identity)");
        Check(Same(ToUnity(Coordinates.SegmentRotation(Quat.Identity)), Quaternion.AngleAxis(90f, Vector3.up)),
              "T-pose facing east -> +90 deg about Unity y: " + ToUnity(Coordinates.SegmentRotation(Quat.Identity)));
        Check(Near(ToUnity(Coordinates.SegmentRotation(Quat.Identity)) * Vector3.forward, Vector3.right),
              "facing east, the avatar faces +x");
        var random = new Random(47);
        for (int k = 0; k < 200; ++k)
        {
            Quat q = RandomRotation(random);
            Quaternion r = ToUnity(Coordinates.SegmentRotation(q));
            Check(Near(r * Vector3.forward, ToUnity(Coordinates.Position(Rotate(q, new Vec3(1f, 0f, 0f))))),
                  "the avatar's forward follows the segment's x, case " + k);
            Check(Near(r * Vector3.left, ToUnity(Coordinates.Position(Rotate(q, new Vec3(0f, 1f, 0f))))),
                  "the avatar's left follows the segment's y, case " + k);
            Check(Near(r * Vector3.up, ToUnity(Coordinates.Position(Rotate(q, new Vec3(0f, 0f, 1f))))),
                  "the avatar's up follows the segment's z, case " + k);
            Check(Quat.AngleDeg(Coordinates.SegmentRotationFromUnity(Coordinates.SegmentRotation(q)), q) < 0.1,
                  "SegmentRotationFromUnity undoes SegmentRotation, case " + k);
        }
    }

    // The sample's table of bones, read from the compiled sample, against our node names from the library.
    static void SampleBones()
    {
        var expected = new System.Collections.Generic.Dictionary<string, HumanBodyBones>
        {
            { "pelvis", HumanBodyBones.Hips }, { "chest", HumanBodyBones.Spine }, { "head", HumanBodyBones.Neck },
        };
        string[] sides = { "left", "right" };
        foreach (string side in sides)
        {
            string s = side == "left" ? "Left" : "Right";
            Func<string, HumanBodyBones> bone = n => (HumanBodyBones)Enum.Parse(typeof(HumanBodyBones), s + n);
            expected[side + "_shoulder"] = bone("Shoulder");
            expected[side + "_upper_arm"] = bone("UpperArm");
            expected[side + "_forearm"] = bone("LowerArm");
            expected[side + "_hand"] = bone("Hand");
            expected[side + "_thigh"] = bone("UpperLeg");
            expected[side + "_shank"] = bone("LowerLeg");
            expected[side + "_foot"] = bone("Foot");
            expected[side + "_thumb_metacarpal"] = bone("ThumbProximal");
            expected[side + "_thumb_proximal"] = bone("ThumbIntermediate");
            expected[side + "_thumb_distal"] = bone("ThumbDistal");
            foreach (string finger in new[] { "index", "middle", "ring", "little" })
            {
                string f = char.ToUpper(finger[0]) + finger.Substring(1);
                expected[side + "_" + finger + "_proximal"] = bone(f + "Proximal");
                expected[side + "_" + finger + "_middle"] = bone(f + "Intermediate");
                expected[side + "_" + finger + "_distal"] = bone(f + "Distal");
            }
        }
        Check(expected.Count == Limits.NodeCount, "the expected table covers 47 nodes");

        FieldInfo field = typeof(ImucapHumanoid).GetField("kBones", BindingFlags.NonPublic | BindingFlags.Static);
        Check(field != null, "the sample has its bone table");
        if (field == null) return;
        var bones = (HumanBodyBones[])field.GetValue(null);
        Check(bones.Length == Limits.NodeCount, "the sample maps " + bones.Length + " nodes (47)");
        for (int i = 0; i < Math.Min(bones.Length, Limits.NodeCount); ++i)
        {
            string name = Native.NodeName(i);
            HumanBodyBones want;
            Check(expected.TryGetValue(name, out want) && bones[i] == want,
                  "node " + i + " (" + name + ") drives " + bones[i] + (expected.ContainsKey(name) ? " (expected " +
                  expected[name] + ")" : ""));
        }
    }

    static object Field(object o, string name)
    {
        return o.GetType().GetField(name, BindingFlags.NonPublic | BindingFlags.Instance).GetValue(o);
    }

    static void Invoke(object o, string method)
    {
        o.GetType().GetMethod(method, BindingFlags.NonPublic | BindingFlags.Instance).Invoke(o, null);
    }

    /// <summary>Runs the sample's Awake and OnEnable on a stand-in avatar (no bones), waits for its connecting
    /// thread, and returns the error the sample keeps for the main thread.</summary>
    static string ConnectError(Action<ImucapHumanoid> configure)
    {
        var root = new Transform();
        var sample = new ImucapHumanoid();
        UnityEngineStandIn.Scene.Attach(root, sample, new Animator());
        configure(sample);
        Invoke(sample, "Awake");
        Invoke(sample, "OnEnable");
        var connector = (System.Threading.Thread)Field(sample, "connector_");
        if (!connector.Join(30000)) throw new Exception("the sample's connecting thread did not finish");
        var error = (string)Field(sample, "connectError_");
        Check(!sample.Connected, "not connected after a failed connect");
        Invoke(sample, "Update");  // logs the error (stand-in Debug: stderr) and clears it
        Check(Field(sample, "connectError_") == null, "Update reports the error once");
        Invoke(sample, "OnDisable");
        return error;
    }

    // A connect that fails, in any way, reaches the main thread as an error instead of leaving the worker thread
    // as an exception (which ends the process).
    static void SampleConnectFailures()
    {
        string e = ConnectError(s => { s.useSimulator = false; s.device = "not a device"; });
        Check(e != null && e.Contains("invalid"), "a bad device id is reported: " + e);
        e = ConnectError(s => { s.simulatorMotion = new string('m', 300); });
        Check(e != null && e.Contains("Motion"), "a simulator motion name over 255 bytes is reported: " + e);
        e = ConnectError(s => { s.simulatorMotion = "builtin:moonwalk"; });
        Check(e != null && e.Length > 0, "an unknown simulator motion is reported: " + e);
    }

    static int Main()
    {
        try
        {
            StandIn();
            Conversion();
            SegmentRotation();
            SampleBones();
            SampleConnectFailures();
        }
        catch (Exception e)
        {
            Console.Error.WriteLine("FAILED with an exception: " + e);
            return 1;
        }
        if (failures > 0)
        {
            Console.Error.WriteLine(failures + " check(s) failed");
            return 1;
        }
        Console.Error.WriteLine("Unity package: all checks passed");
        return 0;
    }
}
