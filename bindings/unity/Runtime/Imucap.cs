// Imucap.cs: the C# binding of libimucap (api/c/include/imucap/imucap.h), for Unity and any .NET/Mono program; the
// Runtime of the Unity package org.imucap.unity (bindings/unity, docs/unity.md).
//
// Three layers:
//   - Native: the P/Invoke declarations, one per C function (DllImport "imucap": libimucap.so, imucap.dll).
//   - Blittable structs (Frame, Segment, Hand, ...) laid out exactly like the C structs: sequential, fixed-width
//     fields, no bool, fixed buffers for the C arrays. A Frame is filled in place by the library (no marshalling
//     copy, no garbage per poll). Build with unsafe code allowed (in the Unity package the assembly definition
//     Imucap.Runtime has allowUnsafeCode; elsewhere mcs/csc -unsafe).
//   - Session: an IDisposable wrapper that turns negative status codes into ImucapException.
// Coordinates converts the ENU right-handed z-up world of imucap into Unity's left-handed y-up world.
//
// Thread rules are the C library's (imucap.h): any thread may call; Poll never waits; control calls are serialised
// inside the session; Dispose must be the last call, made when no other call on the session runs.

using System;
using System.Runtime.InteropServices;
using System.Text;

namespace Imucap
{
    /// <summary>Status codes of the C ABI (IMUCAP_OK, IMUCAP_ERROR_*).</summary>
    public enum Status
    {
        Ok = 0,
        InvalidArgument = -1,
        NotFound = -2,
        Timeout = -3,
        Io = -4,
        Protocol = -5,
        Corrupt = -6,
        Unsupported = -7,
        Busy = -8,
        Ambiguous = -9,
        Cancelled = -10,
        State = -11,
        AbiMismatch = -12,
        NoMemory = -13,
        Internal = -14,
    }

    public enum CalibrationStep { Gyro = 0, Mag = 1, TPose = 2, NPose = 3 }
    public enum CalibrationPhase : byte { Idle = 0, Running = 1, Done = 2, Failed = 3 }
    public enum LinkPhase : byte
    {
        Searching = 0, Claiming = 1, Connected = 2, Streaming = 3, Reconnecting = 4, Stopped = 5, Failed = 6, Replay = 7,
    }
    public enum LogLevel { Trace = 0, Debug = 1, Info = 2, Warn = 3, Error = 4, Off = 5 }

    [Flags]
    public enum SegmentFlags : ushort
    {
        None = 0,
        Present = 1 << 0,
        Driven = 1 << 1,
        Aligned = 1 << 2,
        GyroCalibrated = 1 << 3,
        MagCalibrated = 1 << 4,
        MagDisturbed = 1 << 5,
        AtRest = 1 << 6,
        HasEnd = 1 << 7,
        Placed = 1 << 8,   // a hand whose arm has no sensor: at its place or a tracker's pose, not on its forearm
        Tracked = 1 << 9,  // a hand that follows a tracker pose (Session.SetHandPose)
        Stale = 1 << 10,   // the sensor has no data right now: held at its last rotation on its parent
        Lost = 1 << 11,    // no data for over a second (still held)
    }

    /// <summary>The nodes a suit has fitted (imucap_simulator_config.configuration).</summary>
    public enum SuitConfiguration : ushort { Full = 0, Upper = 1, Lower = 2, Hands = 3, LeftHand = 4, RightHand = 5 }

    [Flags]
    public enum ObjectFlags : byte
    {
        None = 0, Grabbable = 1 << 0, HeldLeft = 1 << 1, HeldRight = 1 << 2, Touched = 1 << 3, Falling = 1 << 4,
    }

    /// <summary>Struct identifiers of imucap_struct_size().</summary>
    public enum StructId
    {
        Vec3 = 0, Quat = 1, Segment = 2, Hand = 3, Object = 4, Hardware = 5, Calibration = 6, Recording = 7,
        Frame = 8, SessionConfig = 9, SimulatorConfig = 10, Stats = 11, LogMessage = 12,
    }

    /// <summary>The C constants (imucap.h).</summary>
    public static class Limits
    {
        public const int NodeCount = 47;
        public const int MaxObjects = 64;
        public const int MaxHandContacts = 16;
        public const int LabelSize = 32;
        public const int MessageSize = 160;
        public const int PathSize = 256;
        public const int LogTextSize = 256;
        public const int LeftHand = 0;
        public const int RightHand = 1;
    }

    /// <summary>World ENU (x east, y north, z up), metres.</summary>
    [StructLayout(LayoutKind.Sequential)]
    public struct Vec3
    {
        public float X, Y, Z;
        public Vec3(float x, float y, float z) { X = x; Y = y; Z = z; }
        public override string ToString() { return "(" + X + ", " + Y + ", " + Z + ")"; }
    }

    /// <summary>Hamilton unit quaternion, w first (as in C).</summary>
    [StructLayout(LayoutKind.Sequential)]
    public struct Quat
    {
        public float W, X, Y, Z;
        public Quat(float w, float x, float y, float z) { W = w; X = x; Y = y; Z = z; }
        public static Quat Identity { get { return new Quat(1f, 0f, 0f, 0f); } }

        /// <summary>Hamilton product a * b (apply b, then a).</summary>
        public static Quat operator *(Quat a, Quat b)
        {
            return new Quat(
                a.W * b.W - a.X * b.X - a.Y * b.Y - a.Z * b.Z,
                a.W * b.X + a.X * b.W + a.Y * b.Z - a.Z * b.Y,
                a.W * b.Y - a.X * b.Z + a.Y * b.W + a.Z * b.X,
                a.W * b.Z + a.X * b.Y - a.Y * b.X + a.Z * b.W);
        }

        /// <summary>The angle between two rotations, degrees.</summary>
        public static double AngleDeg(Quat a, Quat b)
        {
            double dot = Math.Abs((double)a.W * b.W + (double)a.X * b.X + (double)a.Y * b.Y + (double)a.Z * b.Z);
            return 2.0 * Math.Acos(Math.Min(1.0, dot)) * 180.0 / Math.PI;
        }

        public override string ToString() { return "(" + W + ", " + X + ", " + Y + ", " + Z + ")"; }
    }

    /// <summary>imucap_segment (60 bytes).</summary>
    [StructLayout(LayoutKind.Sequential)]
    public struct Segment
    {
        public Quat QWorldSegment;   // the segment's orientation
        public Quat QWorldSensor;    // the fused sensor orientation
        public Vec3 JointM;          // the segment's joint (proximal end), world, m
        public Vec3 EndM;            // the free end when Flags has HasEnd
        public ushort FlagBits;
        public byte Health;
        public sbyte Channel;
        public SegmentFlags Flags { get { return (SegmentFlags)FlagBits; } }
    }

    /// <summary>imucap_hand (88 bytes).</summary>
    [StructLayout(LayoutKind.Sequential)]
    public unsafe struct Hand
    {
        public byte Present;
        public sbyte Gesture;        // stable gesture class, -1 none
        public sbyte RawGesture;
        public byte ContactCount;
        public float Confidence;
        public fixed byte GestureLabelBytes[Limits.LabelSize];
        public short Holding;        // index into Frame objects, -1 none
        public fixed short Contacts[Limits.MaxHandContacts];
        public ushort Reserved0;
        public Vec3 PalmM;

        public string GestureLabel { get { fixed (byte* p = GestureLabelBytes) { return Text.Read(p, Limits.LabelSize); } } }
        public short Contact(int i)
        {
            if (i < 0 || i >= ContactCount) throw new ArgumentOutOfRangeException("i");
            fixed (short* p = Contacts) { return p[i]; }
        }
    }

    /// <summary>imucap_object (68 bytes).</summary>
    [StructLayout(LayoutKind.Sequential)]
    public unsafe struct ObjectPose
    {
        public fixed byte IdBytes[Limits.LabelSize];
        public Vec3 PositionM;
        public Quat QWorldObject;
        public float BoundingRadiusM;
        public byte FlagBits;
        public fixed byte Reserved[3];

        public string Id { get { fixed (byte* p = IdBytes) { return Text.Read(p, Limits.LabelSize); } } }
        public ObjectFlags Flags { get { return (ObjectFlags)FlagBits; } }
    }

    /// <summary>imucap_hardware (88 bytes).</summary>
    [StructLayout(LayoutKind.Sequential)]
    public unsafe struct Hardware
    {
        public ulong DeviceId;
        public ulong FramesReceived;
        public ulong FramesLost;
        public ulong Reconnects;
        public fixed byte DeviceNameBytes[Limits.LabelSize];
        public float FrameRateHz;
        public float BoardTempC;
        public float RttMs;
        public ushort SampleRateHz;
        public byte PhaseByte;
        public byte BatteryPercent;
        public byte Charging;
        public sbyte WifiRssiDbm;
        public byte NodesOk;
        public fixed byte Reserved[5];

        public string DeviceName { get { fixed (byte* p = DeviceNameBytes) { return Text.Read(p, Limits.LabelSize); } } }
        public LinkPhase Phase { get { return (LinkPhase)PhaseByte; } }
    }

    /// <summary>imucap_calibration (168 bytes).</summary>
    [StructLayout(LayoutKind.Sequential)]
    public unsafe struct Calibration
    {
        public byte StepByte;
        public byte PhaseByte;
        public byte Aligned;
        public byte Reserved0;
        public float Progress;
        public fixed byte MessageBytes[Limits.MessageSize];

        public CalibrationStep Step { get { return (CalibrationStep)StepByte; } }
        public CalibrationPhase Phase { get { return (CalibrationPhase)PhaseByte; } }
        public string Message { get { fixed (byte* p = MessageBytes) { return Text.Read(p, Limits.MessageSize); } } }
    }

    /// <summary>imucap_recording (440 bytes).</summary>
    [StructLayout(LayoutKind.Sequential)]
    public unsafe struct Recording
    {
        public ulong Frames;
        public ulong Bytes;
        public byte Active;
        public fixed byte Reserved[7];
        public fixed byte PathBytes[Limits.PathSize];
        public fixed byte ErrorBytes[Limits.MessageSize];

        public string Path { get { fixed (byte* p = PathBytes) { return Text.Read(p, Limits.PathSize); } } }
        public string Error { get { fixed (byte* p = ErrorBytes) { return Text.Read(p, Limits.MessageSize); } } }
    }

    /// <summary>imucap_frame (8112 bytes): one solved frame, filled in place by Session.Poll.</summary>
    [StructLayout(LayoutKind.Sequential)]
    public unsafe struct Frame
    {
        public const int SegmentSize = 60, HandSize = 88, ObjectSize = 68;

        public uint StructSize;
        public uint Sequence;
        public ulong FrameIndex;     // frames solved since connecting; 0: none yet
        public ulong DeviceTimeUs;
        public long TimeUs;          // session time of the frame, us
        public long LatencyUs;       // arrival at the host -> snapshot, us
        public long AgeUs;           // snapshot -> this poll, us
        public Vec3 RootM;           // the pelvis joint, world, m
        public ushort ObjectCount;
        public ushort Reserved0;
        fixed byte segments_[Limits.NodeCount * SegmentSize];
        fixed byte hands_[2 * HandSize];
        fixed byte objects_[Limits.MaxObjects * ObjectSize];
        public uint Reserved1;
        public Hardware Hardware;
        public Calibration Calibration;
        public Recording Recording;

        /// <summary>A zeroed frame with StructSize set: pass it by ref to Session.Poll.</summary>
        public static Frame Create()
        {
            Frame f = new Frame();
            f.StructSize = (uint)Marshal.SizeOf(typeof(Frame));
            return f;
        }

        /// <summary>Node i (0..46, Native.NodeName gives the names).</summary>
        public Segment SegmentAt(int i)
        {
            if (i < 0 || i >= Limits.NodeCount) throw new ArgumentOutOfRangeException("i");
            fixed (byte* p = segments_) { return ((Segment*)p)[i]; }
        }
        /// <summary>Limits.LeftHand or Limits.RightHand.</summary>
        public Hand HandAt(int side)
        {
            if (side < 0 || side > 1) throw new ArgumentOutOfRangeException("side");
            fixed (byte* p = hands_) { return ((Hand*)p)[side]; }
        }
        public ObjectPose ObjectAt(int i)
        {
            if (i < 0 || i >= ObjectCount) throw new ArgumentOutOfRangeException("i");
            fixed (byte* p = objects_) { return ((ObjectPose*)p)[i]; }
        }
    }

    /// <summary>imucap_session_config (100 bytes). Start from SessionConfig.Default().</summary>
    [StructLayout(LayoutKind.Sequential)]
    public unsafe struct SessionConfig
    {
        public uint StructSize;
        public ushort SampleRateHz;      // 0 keeps the suit's
        public ushort DiscoveryPort;     // default 47800
        public uint FindTimeoutMs;       // default 5000
        public uint DiscoveryWindowMs;   // default 1500
        public float GyroCalibrationS;   // default 3
        public float MagCalibrationS;    // default 20
        public float PoseCalibrationS;   // default 3
        public byte Reconnect;
        public byte LoadCalibrationFromSuit;
        public byte StoreCalibrationOnSuit;
        public byte LogLevelByte;
        public byte LogToStderr;
        public fixed byte Reserved[3];
        public fixed byte BindAddressBytes[64];

        public static SessionConfig Default()
        {
            SessionConfig c;
            Native.imucap_session_config_init(out c);
            return c;
        }
        public LogLevel LogLevel { get { return (LogLevel)LogLevelByte; } set { LogLevelByte = (byte)value; } }
        public string BindAddress
        {
            get { fixed (byte* p = BindAddressBytes) { return Text.Read(p, 64); } }
            set { fixed (byte* p = BindAddressBytes) { Text.Write(value, p, 64, "BindAddress"); } }
        }
    }

    /// <summary>imucap_simulator_config (280 bytes). Start from SimulatorConfig.Default().</summary>
    [StructLayout(LayoutKind.Sequential)]
    public unsafe struct SimulatorConfig
    {
        public uint StructSize;
        public ushort SampleRateHz;      // 100, 200, 400, 500, 1000; default 200
        public SuitConfiguration Configuration;  // the nodes fitted; default Full
        public ulong Seed;
        public float HeightM;            // 0.5..2.5, default 1.75
        public float HoldTPoseS;         // a still T-pose this long first (calibration), then the motion
        public fixed byte MotionBytes[Limits.PathSize];

        public static SimulatorConfig Default()
        {
            SimulatorConfig c;
            Native.imucap_simulator_config_init(out c);
            return c;
        }
        /// <summary>"builtin:idle", "builtin:tpose", "builtin:spin", a BVH file, "still", "slow-rotation".</summary>
        public string Motion
        {
            get { fixed (byte* p = MotionBytes) { return Text.Read(p, Limits.PathSize); } }
            set { fixed (byte* p = MotionBytes) { Text.Write(value, p, Limits.PathSize, "Motion"); } }
        }
    }

    /// <summary>imucap_stats (104 bytes).</summary>
    [StructLayout(LayoutKind.Sequential)]
    public struct Stats
    {
        public uint StructSize;
        public uint Reserved0;
        public ulong FramesSolved;
        public ulong FramesDropped;
        public ulong CommandsApplied;
        public ulong CalibrationWrites;
        public ulong CalibrationWriteErrors;
        public ulong FramesReceived;
        public ulong FramesLost;
        public ulong CrcErrors;
        public ulong Malformed;
        public ulong Reconnects;
        public ulong Polls;
        public ulong LogLinesDropped;
    }

    /// <summary>imucap_log_message (296 bytes).</summary>
    [StructLayout(LayoutKind.Sequential)]
    public unsafe struct LogMessage
    {
        public uint StructSize;
        public int LevelValue;
        public fixed byte ComponentBytes[Limits.LabelSize];
        public fixed byte TextBytes[Limits.LogTextSize];

        public LogLevel Level { get { return (LogLevel)LevelValue; } }
        public string Component { get { fixed (byte* p = ComponentBytes) { return Imucap.Text.Read(p, Limits.LabelSize); } } }
        public string Text { get { fixed (byte* p = TextBytes) { return Imucap.Text.Read(p, Limits.LogTextSize); } } }
    }

    /// <summary>UTF-8, NUL-terminated text in fixed buffers and from the library.</summary>
    public static unsafe class Text
    {
        public static string Read(byte* p, int capacity)
        {
            int n = 0;
            while (n < capacity && p[n] != 0) ++n;
            return n == 0 ? "" : Encoding.UTF8.GetString(p, n);
        }
        public static string Read(IntPtr p)
        {
            if (p == IntPtr.Zero) return null;
            byte* b = (byte*)p;
            int n = 0;
            while (b[n] != 0) ++n;
            return n == 0 ? "" : Encoding.UTF8.GetString(b, n);
        }
        public static void Write(string value, byte* p, int capacity, string what)
        {
            byte[] bytes = Encoding.UTF8.GetBytes(value ?? "");
            if (bytes.Length >= capacity)
                throw new ArgumentException(what + " has " + bytes.Length + " bytes (at most " + (capacity - 1) + ")");
            for (int i = 0; i < capacity; ++i) p[i] = i < bytes.Length ? bytes[i] : (byte)0;
        }
        /// <summary>A NUL-terminated UTF-8 copy for a const char* argument.</summary>
        public static byte[] Utf8z(string value)
        {
            if (value == null) return null;
            byte[] bytes = Encoding.UTF8.GetBytes(value);
            byte[] z = new byte[bytes.Length + 1];
            Buffer.BlockCopy(bytes, 0, z, 0, bytes.Length);
            return z;
        }
    }

    /// <summary>The C functions, one to one.</summary>
    public static class Native
    {
        public const string Library = "imucap";

        [DllImport(Library)] public static extern uint imucap_version();
        [DllImport(Library)] public static extern IntPtr imucap_version_string();
        [DllImport(Library)] public static extern IntPtr imucap_error_string(int code);
        [DllImport(Library)] public static extern int imucap_node_count();
        [DllImport(Library)] public static extern IntPtr imucap_node_name(int node);
        [DllImport(Library)] public static extern int imucap_node_parent(int node);
        [DllImport(Library)] public static extern int imucap_node_find(byte[] name);
        [DllImport(Library)] public static extern uint imucap_struct_size(int which);
        [DllImport(Library)] public static extern void imucap_frame_init(ref Frame frame);
        [DllImport(Library)] public static extern void imucap_session_config_init(out SessionConfig config);
        [DllImport(Library)] public static extern void imucap_simulator_config_init(out SimulatorConfig config);
        [DllImport(Library)] public static extern int imucap_session_create(ref SessionConfig config, out IntPtr session);
        [DllImport(Library)] public static extern void imucap_session_destroy(IntPtr session);
        [DllImport(Library)] public static extern int imucap_session_connect(IntPtr session, byte[] device);
        [DllImport(Library)] public static extern int imucap_session_connect_simulator(IntPtr session, ref SimulatorConfig config);
        [DllImport(Library)] public static extern int imucap_session_disconnect(IntPtr session);
        [DllImport(Library)] public static extern int imucap_session_poll(IntPtr session, ref Frame frame);
        [DllImport(Library)] public static extern int imucap_session_calibrate(IntPtr session, int step);
        [DllImport(Library)] public static extern int imucap_session_cancel_calibration(IntPtr session);
        [DllImport(Library)] public static extern int imucap_session_set_hand_pose(IntPtr session, int hand, ref Vec3 positionM, ref Quat qWorldHand);
        /// <summary>The same C function with q_world_hand NULL (pass IntPtr.Zero): a position only.</summary>
        [DllImport(Library)] public static extern int imucap_session_set_hand_pose(IntPtr session, int hand, ref Vec3 positionM, IntPtr noRotation);
        [DllImport(Library)] public static extern int imucap_session_clear_hand_pose(IntPtr session, int hand);
        [DllImport(Library)] public static extern int imucap_session_load_scene(IntPtr session, byte[] sceneJson);
        [DllImport(Library)] public static extern int imucap_session_load_scene_file(IntPtr session, byte[] path);
        [DllImport(Library)] public static extern int imucap_session_start_recording(IntPtr session, byte[] path);
        [DllImport(Library)] public static extern int imucap_session_stop_recording(IntPtr session);
        [DllImport(Library)] public static extern int imucap_session_stats(IntPtr session, ref Stats stats);
        [DllImport(Library)] public static extern int imucap_session_next_log(IntPtr session, ref LogMessage line);
        [DllImport(Library)] public static extern IntPtr imucap_last_error_message(IntPtr session);
        [DllImport(Library)] public static extern void imucap_unity_position(ref Vec3 enu, out Vec3 unity);
        [DllImport(Library)] public static extern void imucap_unity_rotation(ref Quat enu, out Quat unity);
        [DllImport(Library)] public static extern void imucap_unity_segment_rotation(ref Quat qWorldSegment, out Quat unity);

        public static string VersionString() { return Text.Read(imucap_version_string()); }
        public static string ErrorString(int code) { return Text.Read(imucap_error_string(code)); }
        public static string NodeName(int node) { return Text.Read(imucap_node_name(node)); }
        public static int NodeParent(int node) { return imucap_node_parent(node); }
    }

    /// <summary>A negative status code from the library, with its detail text.</summary>
    public class ImucapException : Exception
    {
        public Status Status { get; private set; }
        public int Code { get { return (int)Status; } }
        public string Detail { get; private set; }

        public ImucapException(int code, string detail)
            : base(Native.ErrorString(code) + (string.IsNullOrEmpty(detail) ? "" : ": " + detail))
        {
            Status = (Status)code;
            Detail = detail ?? "";
        }
    }

    /// <summary>One session with one suit (or the built-in simulator). Dispose() releases everything.</summary>
    public sealed class Session : IDisposable
    {
        IntPtr handle_;

        /// <summary>Checks that this binding and the loaded library agree on the major version and on every
        /// struct's size (throws ImucapException with Status.AbiMismatch when not).</summary>
        public static void CheckAbi()
        {
            uint v = Native.imucap_version();
            if ((v >> 16) != 0)
                throw new ImucapException((int)Status.AbiMismatch, "the library is version " + Native.VersionString() +
                                          ", this binding is for 0.x");
            Check(StructId.Vec3, typeof(Vec3));
            Check(StructId.Quat, typeof(Quat));
            Check(StructId.Segment, typeof(Segment));
            Check(StructId.Hand, typeof(Hand));
            Check(StructId.Object, typeof(ObjectPose));
            Check(StructId.Hardware, typeof(Hardware));
            Check(StructId.Calibration, typeof(Calibration));
            Check(StructId.Recording, typeof(Recording));
            Check(StructId.Frame, typeof(Frame));
            Check(StructId.SessionConfig, typeof(SessionConfig));
            Check(StructId.SimulatorConfig, typeof(SimulatorConfig));
            Check(StructId.Stats, typeof(Stats));
            Check(StructId.LogMessage, typeof(LogMessage));
        }

        static void Check(StructId id, Type type)
        {
            uint native = Native.imucap_struct_size((int)id);
            int managed = Marshal.SizeOf(type);
            if (native != managed)
                throw new ImucapException((int)Status.AbiMismatch, type.Name + " has " + managed +
                                          " bytes here, the library's has " + native);
        }

        public Session() : this(SessionConfig.Default()) { }

        public Session(SessionConfig config)
        {
            CheckAbi();
            IntPtr h;
            int code = Native.imucap_session_create(ref config, out h);
            if (code < 0) throw new ImucapException(code, "creating the session");
            handle_ = h;
        }

        ~Session() { Release(); }

        public void Dispose()
        {
            Release();
            GC.SuppressFinalize(this);
        }

        void Release()
        {
            IntPtr h = handle_;
            handle_ = IntPtr.Zero;
            if (h != IntPtr.Zero) Native.imucap_session_destroy(h);
        }

        IntPtr Handle
        {
            get
            {
                if (handle_ == IntPtr.Zero) throw new ObjectDisposedException("Imucap.Session");
                return handle_;
            }
        }

        int Checked(int code)
        {
            if (code < 0) throw new ImucapException(code, Text.Read(Native.imucap_last_error_message(handle_)));
            return code;
        }

        /// <summary>"auto", a decimal id or a 0x-hex id. Blocks until frames flow (up to the find timeout).</summary>
        public void Connect(string device) { Checked(Native.imucap_session_connect(Handle, Text.Utf8z(device))); }

        /// <summary>Starts the built-in simulated suit and connects to it.</summary>
        public void ConnectSimulator(SimulatorConfig config)
        {
            Checked(Native.imucap_session_connect_simulator(Handle, ref config));
        }
        public void ConnectSimulator() { ConnectSimulator(SimulatorConfig.Default()); }

        public void Disconnect() { Checked(Native.imucap_session_disconnect(Handle)); }

        /// <summary>Copies the newest frame into `frame` (create it once with Frame.Create() and reuse it); true when
        /// it is newer than the previous poll's. Never blocks.</summary>
        public bool Poll(ref Frame frame) { return Checked(Native.imucap_session_poll(Handle, ref frame)) == 1; }

        public void Calibrate(CalibrationStep step) { Checked(Native.imucap_session_calibrate(Handle, (int)step)); }
        public void CancelCalibration() { Checked(Native.imucap_session_cancel_calibration(Handle)); }
        /// <summary>A tracker's pose (a VR controller) for a hand whose arm has no sensor (Limits.LeftHand or
        /// RightHand): the wrist at positionM (world ENU, metres), the hand turned to qWorldHand. Never waits; applied
        /// before the next frame, so it may be called every rendered frame. From Unity: Coordinates.EnuPosition and
        /// Coordinates.SegmentRotationFromUnity.</summary>
        public void SetHandPose(int hand, Vec3 positionM, Quat qWorldHand)
        {
            Checked(Native.imucap_session_set_hand_pose(Handle, hand, ref positionM, ref qWorldHand));
        }
        /// <summary>As SetHandPose, the wrist only: the glove keeps turning the hand.</summary>
        public void SetHandPosition(int hand, Vec3 positionM)
        {
            Checked(Native.imucap_session_set_hand_pose(Handle, hand, ref positionM, IntPtr.Zero));
        }
        /// <summary>Releases the hand from its tracker pose: back to its configured place.</summary>
        public void ClearHandPose(int hand) { Checked(Native.imucap_session_clear_hand_pose(Handle, hand)); }
        public void LoadScene(string sceneJson) { Checked(Native.imucap_session_load_scene(Handle, Text.Utf8z(sceneJson))); }
        public void LoadSceneFile(string path) { Checked(Native.imucap_session_load_scene_file(Handle, Text.Utf8z(path))); }
        public void StartRecording(string path) { Checked(Native.imucap_session_start_recording(Handle, Text.Utf8z(path))); }
        public void StopRecording() { Checked(Native.imucap_session_stop_recording(Handle)); }

        public Stats GetStats()
        {
            Stats s = new Stats();
            s.StructSize = (uint)Marshal.SizeOf(typeof(Stats));
            Checked(Native.imucap_session_stats(Handle, ref s));
            return s;
        }

        /// <summary>The oldest queued log line, if any. Never blocks.</summary>
        public bool NextLog(out LogMessage line)
        {
            line = new LogMessage();
            line.StructSize = (uint)Marshal.SizeOf(typeof(LogMessage));
            return Checked(Native.imucap_session_next_log(Handle, ref line)) == 1;
        }
    }

    /// <summary>
    /// imucap's world is ENU, right-handed, z up (x east, y north, z up), metres. Unity's is left-handed, y up. With
    /// Unity +x = east, +y = up, +z = north, a point (x, y, z) becomes (x, z, y): swapping two axes is a reflection,
    /// which is what turns right-handed into left-handed. A rotation q = (w, x, y, z) between two frames that are
    /// both converted that way becomes (w, -x, -z, -y) (the axis is reflected and, because a reflection reverses the
    /// sense of turning, the angle changes sign). Unity's Quaternion is (x, y, z, w): new Quaternion(-x, -z, -y, w).
    ///
    /// A segment's frame is the body frame (x forward, y left, z up) in the T-pose; a Unity avatar's T-pose faces
    /// +z with left = -x, up = +y. SegmentRotation(q) = Rotation(q) * (90 degrees about Unity's +y) is therefore the
    /// world rotation that takes the avatar's bone from its T-pose (facing north, +z) to the segment's pose:
    ///   bone.rotation = avatarRoot.rotation * SegmentRotation(q_world_segment) * boneRestRotationRelativeToRoot.
    /// A performer in the T-pose facing north gives the identity.
    /// </summary>
    public static class Coordinates
    {
        public static Vec3 Position(Vec3 enu) { return new Vec3(enu.X, enu.Z, enu.Y); }

        public static Quat Rotation(Quat q) { return new Quat(q.W, -q.X, -q.Z, -q.Y); }

        const float kHalfSqrt2 = 0.70710678118654752f;

        public static Quat SegmentRotation(Quat qWorldSegment)
        {
            return Rotation(qWorldSegment) * new Quat(kHalfSqrt2, 0f, kHalfSqrt2, 0f);
        }

        /// <summary>The inverse of Position (the same swap): a Unity point back to ENU, e.g. for SetHandPose.</summary>
        public static Vec3 EnuPosition(Vec3 unity) { return new Vec3(unity.X, unity.Z, unity.Y); }

        /// <summary>The inverse of SegmentRotation: a Unity world rotation of an avatar bone relative to its T-pose
        /// facing +z back to q_world_segment, e.g. a VR controller's pose for SetHandPose.</summary>
        public static Quat SegmentRotationFromUnity(Quat unity)
        {
            return Rotation(unity * new Quat(kHalfSqrt2, 0f, -kHalfSqrt2, 0f));
        }
    }
}
