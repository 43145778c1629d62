// The C# binding against the real libimucap.so under Mono: the structs match the C layout, errors become
// exceptions, and a session on the built-in simulator calibrates (gyroscope, T-pose) and reads moving poses.

using System;
using System.Diagnostics;
using System.Runtime.InteropServices;
using System.Threading;
using Imucap;

static class ImucapTest
{
    static int failures = 0;

    static void Check(bool condition, string what)
    {
        if (condition) return;
        Console.Error.WriteLine("FAILED: " + what);
        ++failures;
    }

    static void Expect(Status expected, Action action, string what)
    {
        try
        {
            action();
            Check(false, what + ": no exception (expected " + expected + ")");
        }
        catch (ImucapException e)
        {
            Check(e.Status == expected, what + ": " + e.Status + " (expected " + expected + "): " + e.Message);
            Check(e.Detail.Length > 0, what + ": the exception carries the library's detail text");
        }
    }

    static void Layout()
    {
        Session.CheckAbi();  // every struct's size against imucap_struct_size()
        Check(Marshal.SizeOf(typeof(Frame)) == 8112, "Frame is 8112 bytes");
        Check((int)Marshal.OffsetOf(typeof(Frame), "segments_") == 64, "Frame.segments at 64");
        Check((int)Marshal.OffsetOf(typeof(Frame), "hands_") == 2884, "Frame.hands at 2884");
        Check((int)Marshal.OffsetOf(typeof(Frame), "objects_") == 3060, "Frame.objects at 3060");
        Check((int)Marshal.OffsetOf(typeof(Frame), "Hardware") == 7416, "Frame.hardware at 7416");
        Check((int)Marshal.OffsetOf(typeof(Frame), "Calibration") == 7504, "Frame.calibration at 7504");
        Check((int)Marshal.OffsetOf(typeof(Frame), "Recording") == 7672, "Frame.recording at 7672");
        Check((int)Marshal.OffsetOf(typeof(Hand), "PalmM") == 76, "Hand.palm_m at 76");
        Check((int)Marshal.OffsetOf(typeof(Hardware), "SampleRateHz") == 76, "Hardware.sample_rate_hz at 76");
        Check((int)Marshal.OffsetOf(typeof(SimulatorConfig), "Seed") == 8, "SimulatorConfig.seed at 8");

        Check(Native.imucap_version() >> 16 == 0, "major version 0");
        Check(Native.VersionString().Split('.').Length == 3, "version string " + Native.VersionString());
        Check(Native.imucap_node_count() == Limits.NodeCount, "47 nodes");
        Check(Native.NodeName(0) == "pelvis", "node 0 is the pelvis");
        Check(Native.NodeName(46) == "right_little_distal", "node 46");
        Check(Native.NodeName(47) == null, "no node 47");
        Check(Native.NodeParent(0) == -1, "the pelvis is the root");
        Check(Native.imucap_node_find(Text.Utf8z("left_forearm")) == 5, "find left_forearm");
        for (int i = 1; i < Limits.NodeCount; ++i) Check(Native.NodeParent(i) < i, "parents come first");
    }

    static void Conversions()
    {
        // The managed conversions equal the library's (imucap_unity_*), for a spread of rotations.
        var random = new Random(5);
        for (int k = 0; k < 100; ++k)
        {
            var q = new Quat((float)random.NextDouble() - 0.5f, (float)random.NextDouble() - 0.5f,
                             (float)random.NextDouble() - 0.5f, (float)random.NextDouble() - 0.5f);
            float n = (float)Math.Sqrt(q.W * q.W + q.X * q.X + q.Y * q.Y + q.Z * q.Z);
            q = new Quat(q.W / n, q.X / n, q.Y / n, q.Z / n);
            Quat native;
            Native.imucap_unity_rotation(ref q, out native);
            Check(Quat.AngleDeg(native, Coordinates.Rotation(q)) < 0.1, "Rotation agrees with the library");
            Native.imucap_unity_segment_rotation(ref q, out native);
            Check(Quat.AngleDeg(native, Coordinates.SegmentRotation(q)) < 0.1, "SegmentRotation agrees");
            var v = new Vec3(q.X, q.Y, q.Z);
            Vec3 p;
            Native.imucap_unity_position(ref v, out p);
            Vec3 mine = Coordinates.Position(v);
            Check(p.X == mine.X && p.Y == mine.Y && p.Z == mine.Z, "Position agrees with the library");
        }
        // The way back from Unity undoes the way there.
        for (int k = 0; k < 20; ++k)
        {
            var q = new Quat((float)random.NextDouble() - 0.5f, (float)random.NextDouble() - 0.5f,
                             (float)random.NextDouble() - 0.5f, (float)random.NextDouble() - 0.5f);
            float n = (float)Math.Sqrt(q.W * q.W + q.X * q.X + q.Y * q.Y + q.Z * q.Z);
            q = new Quat(q.W / n, q.X / n, q.Y / n, q.Z / n);
            Check(Quat.AngleDeg(Coordinates.SegmentRotationFromUnity(Coordinates.SegmentRotation(q)), q) < 0.1,
                  "SegmentRotationFromUnity undoes SegmentRotation");
            var v = new Vec3(q.X, q.Y, q.Z);
            Vec3 back = Coordinates.EnuPosition(Coordinates.Position(v));
            Check(back.X == v.X && back.Y == v.Y && back.Z == v.Z, "EnuPosition undoes Position");
        }
        // The T-pose facing north is the avatar's rest: the identity.
        float h = (float)Math.Sqrt(0.5);
        Check(Quat.AngleDeg(Coordinates.SegmentRotation(new Quat(h, 0f, 0f, h)), Quat.Identity) < 0.1,
              "T-pose facing north -> identity");
    }

    static void Errors()
    {
        using (var session = new Session())
        {
            Expect(Status.State, () => session.Calibrate(CalibrationStep.Gyro), "calibrate before connecting");
            Expect(Status.InvalidArgument, () => session.Calibrate((CalibrationStep)7), "unknown step");
            Expect(Status.InvalidArgument, () => session.Connect("not a device"), "bad device text");
            Expect(Status.InvalidArgument, () => session.LoadScene("{ not json"), "bad scene");
            Expect(Status.State, () => session.SetHandPosition(Limits.LeftHand, new Vec3(0f, 0.4f, 1.1f)),
                   "hand pose before connecting");
            Expect(Status.InvalidArgument, () => session.ClearHandPose(2), "hand 2");
            var sim = SimulatorConfig.Default();
            sim.Motion = "builtin:moonwalk";
            Expect(Status.NotFound, () => session.ConnectSimulator(sim), "unknown motion");
            var frame = Frame.Create();
            frame.StructSize = 100;
            Expect(Status.AbiMismatch, () => session.Poll(ref frame), "wrong frame size");
            frame = Frame.Create();
            Check(!session.Poll(ref frame), "nothing new before connecting");
            Check(frame.Hardware.Phase == LinkPhase.Stopped, "stopped before connecting");
        }
        var config = SessionConfig.Default();
        config.SampleRateHz = 333;
        Expect(Status.InvalidArgument, () => new Session(config).Dispose(), "bad rate in the config");
        var disposed = new Session();
        disposed.Dispose();
        disposed.Dispose();
        try
        {
            disposed.Disconnect();
            Check(false, "a disposed session refuses calls");
        }
        catch (ObjectDisposedException)
        {
        }
    }

    delegate bool FramePredicate(ref Frame frame);

    static bool PollUntil(Session session, ref Frame frame, FramePredicate done, double timeoutS)
    {
        var watch = Stopwatch.StartNew();
        while (watch.Elapsed.TotalSeconds < timeoutS)
        {
            if (session.Poll(ref frame) && done(ref frame)) return true;
            LogMessage line;
            while (session.NextLog(out line))
                if (line.Level >= LogLevel.Warn) Console.Error.WriteLine("  log " + line.Component + ": " + line.Text);
            Thread.Sleep(10);
        }
        return false;
    }

    static void Calibrate(Session session, ref Frame frame, CalibrationStep step)
    {
        session.Calibrate(step);
        bool finished = PollUntil(session, ref frame, (ref Frame f) =>
            f.Calibration.Step == step &&
            (f.Calibration.Phase == CalibrationPhase.Done || f.Calibration.Phase == CalibrationPhase.Failed), 30.0);
        if (!finished || frame.Calibration.Phase != CalibrationPhase.Done)
            throw new Exception(step + " calibration did not finish: " + frame.Calibration.Phase + " " +
                                frame.Calibration.Message);
    }

    static void Simulator()
    {
        const float holdS = 9.0f;
        using (var session = new Session())
        {
            var sim = SimulatorConfig.Default();
            sim.HoldTPoseS = holdS;
            sim.Seed = 11;
            Check(sim.Motion == "builtin:idle", "default motion");
            session.ConnectSimulator(sim);
            var frame = Frame.Create();
            if (!PollUntil(session, ref frame, (ref Frame f) => f.FrameIndex > 0, 20.0))
                throw new Exception("no frame from the simulator");
            Check(frame.Hardware.Phase == LinkPhase.Streaming, "streaming");
            Check(frame.Hardware.DeviceName == "imucap-builtin-sim", "device name " + frame.Hardware.DeviceName);
            Check(frame.Hardware.SampleRateHz == 200, "200 Hz");

            Calibrate(session, ref frame, CalibrationStep.Gyro);
            Calibrate(session, ref frame, CalibrationStep.TPose);
            Check(frame.Calibration.Aligned == 1, "aligned after the T-pose step");
            Check(frame.TimeUs < (long)(holdS * 1e6), "calibrated while the performer held the T-pose");
            Console.Error.WriteLine("calibrated by " + (frame.TimeUs * 1e-6).ToString("F2") + " s of session time");

            long movingFromUs = (long)((holdS + 1.5) * 1e6);
            if (!PollUntil(session, ref frame, (ref Frame f) => f.TimeUs >= movingFromUs, 30.0))
                throw new Exception("the session time did not reach the motion");
            var first = new Quat[Limits.NodeCount];
            for (int i = 0; i < Limits.NodeCount; ++i)
            {
                Segment s = frame.SegmentAt(i);
                first[i] = s.QWorldSegment;
                Check((s.Flags & SegmentFlags.Aligned) != 0, Native.NodeName(i) + " aligned");
            }
            Check(frame.SegmentAt(2).JointM.Z > frame.RootM.Z + 0.3f, "the head is above the pelvis");
            long laterUs = frame.TimeUs + 1000000;
            if (!PollUntil(session, ref frame, (ref Frame f) => f.TimeUs >= laterUs, 30.0))
                throw new Exception("the session time did not advance");
            int moved = 0;
            double largest = 0.0;
            for (int i = 0; i < Limits.NodeCount; ++i)
            {
                double a = Quat.AngleDeg(first[i], frame.SegmentAt(i).QWorldSegment);
                if (a > 2.0) ++moved;
                largest = Math.Max(largest, a);
            }
            Console.Error.WriteLine("over 1 s, " + moved + " of 47 segments turned by more than 2 deg (largest " +
                                    largest.ToString("F1") + " deg)");
            Check(moved >= 20, "most segments move");
            Check(largest > 10.0, "some segment turns by more than 10 deg");
            Hand left = frame.HandAt(Limits.LeftHand);
            Check(left.Present == 1, "the left glove is present");

            Stats stats = session.GetStats();
            Check(stats.FramesSolved > 1000, "frames solved: " + stats.FramesSolved);
            Check(stats.Polls > 0, "polls counted");
            session.Disconnect();
            Check(!session.Poll(ref frame) && frame.Hardware.Phase == LinkPhase.Stopped, "stopped after disconnect");
        }
    }

    static float Distance(Vec3 a, Vec3 b)
    {
        float dx = a.X - b.X, dy = a.Y - b.Y, dz = a.Z - b.Z;
        return (float)Math.Sqrt(dx * dx + dy * dy + dz * dz);
    }

    // Gloves only: the hands float at their place; a tracker pose moves and turns one, clearing it brings it back.
    static void HandsOnly()
    {
        using (var session = new Session())
        {
            var sim = SimulatorConfig.Default();
            Check(sim.Configuration == SuitConfiguration.Full, "the full suit by default");
            sim.Configuration = SuitConfiguration.Hands;
            session.ConnectSimulator(sim);
            var frame = Frame.Create();
            if (!PollUntil(session, ref frame, (ref Frame f) => f.FrameIndex > 0, 20.0))
                throw new Exception("no frame from the hands-only simulator");
            Check(frame.Hardware.NodesOk == 32, "32 nodes fitted: " + frame.Hardware.NodesOk);
            const int leftHand = 15;
            Segment hand = frame.SegmentAt(leftHand);
            Check((hand.Flags & SegmentFlags.Placed) != 0, "the left hand is placed");
            Check((hand.Flags & SegmentFlags.Tracked) == 0, "no tracker yet");
            Check((frame.SegmentAt(5).Flags & SegmentFlags.Driven) == 0, "the forearm has no sensor");

            var wrist = new Vec3(-0.3f, 0.5f, 1.2f);
            var turn = new Quat(0.8660254f, 0f, 0f, 0.5f);  // 60 degrees about up
            Expect(Status.InvalidArgument, () => session.SetHandPose(Limits.LeftHand, wrist, new Quat(0f, 0f, 0f, 0f)),
                   "a zero quaternion");
            session.SetHandPose(Limits.LeftHand, wrist, turn);
            Check(PollUntil(session, ref frame,
                            (ref Frame f) => (f.SegmentAt(leftHand).Flags & SegmentFlags.Tracked) != 0, 10.0),
                  "the tracker pose arrives");
            hand = frame.SegmentAt(leftHand);
            Check(Distance(hand.JointM, wrist) < 1e-5f, "the wrist at the tracker: " + hand.JointM);
            Check(Quat.AngleDeg(hand.QWorldSegment, turn) < 0.1, "the hand turned like the tracker");
            var moved = new Vec3(0f, 0.7f, 1.0f);
            session.SetHandPosition(Limits.LeftHand, moved);
            Check(PollUntil(session, ref frame, (ref Frame f) => Distance(f.SegmentAt(leftHand).JointM, moved) < 1e-5f,
                            10.0), "a position only");
            session.ClearHandPose(Limits.LeftHand);
            Check(PollUntil(session, ref frame,
                            (ref Frame f) => (f.SegmentAt(leftHand).Flags & SegmentFlags.Tracked) == 0, 10.0),
                  "released");
            Check((frame.SegmentAt(leftHand).Flags & SegmentFlags.Placed) != 0, "back at its place");
        }
    }

    static int Main()
    {
        try
        {
            Layout();
            Conversions();
            Errors();
            Simulator();
            HandsOnly();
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
        Console.Error.WriteLine("C# binding: all checks passed");
        return 0;
    }
}
