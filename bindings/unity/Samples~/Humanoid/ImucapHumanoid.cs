// ImucapHumanoid.cs: an example MonoBehaviour that drives a Humanoid avatar (Animator with a Humanoid Avatar) from
// imucap, fingers included. The imucap package's Humanoid sample (Package Manager > imucap > Samples > Humanoid);
// its assembly definition references Imucap.Runtime. The project's tests compile it against a stand-in for
// UnityEngine (bindings/unity/Tests~): a compile check, not Unity.
//
// Setup: install the package with its native library (docs/unity.md), import this sample, add this component to
// the avatar's root next to its Animator. The model's rest pose must be a T-pose facing the root's +z (Unity's
// Humanoid import can enforce it: Rig > Configure > Pose > Enforce T-Pose). With useSimulator the built-in simulated
// suit performs; otherwise `device` ("auto" or an id) is connected.
//
// Frames: imucap's world is ENU right-handed z up; Unity's is left-handed y up. Imucap.Coordinates converts with
// Unity +x = east, +y = up, +z = north (see its comment): a performer in the T-pose facing north leaves every bone
// at its rest rotation. Each bone is then set in world space, parents first:
//   bone.rotation = root.rotation * yaw * SegmentRotation(q_world_segment) * restRelativeToRoot[bone]
// and the hips move with the pelvis joint (scaled, relative to where the performer was first seen).

using System;
using System.Threading;
using Imucap;
using UnityEngine;

[RequireComponent(typeof(Animator))]
public class ImucapHumanoid : MonoBehaviour
{
    [Tooltip("Run the built-in simulated suit instead of connecting to a real one")]
    public bool useSimulator = true;
    [Tooltip("\"auto\" (the only suit on the LAN) or a device id such as 0x1A2B3C4D")]
    public string device = "auto";
    [Tooltip("Simulator: builtin:idle, builtin:tpose, builtin:spin or a BVH file")]
    public string simulatorMotion = "builtin:idle";
    [Tooltip("Simulator: seconds the performer holds the T-pose first (time to calibrate)")]
    public float simulatorHoldTPoseS = 8f;
    [Tooltip("Move the hips with the performer (else only rotations are applied)")]
    public bool applyRootPosition = true;
    [Tooltip("Performer metres to avatar units")]
    public float positionScale = 1f;
    [Tooltip("Turns the performer's world about the vertical, degrees (0: north is the root's +z)")]
    public float yawOffsetDeg = 0f;

    // Our 47 nodes (imucap.h order) onto Unity's bones. The chest segment spans the spine and drives Spine (Chest
    // and UpperChest follow rigidly); the head segment spans neck and head and drives Neck (Head follows), or Head
    // when the avatar has no neck. The thumb's metacarpal is Unity's ThumbProximal.
    static readonly HumanBodyBones[] kBones =
    {
        HumanBodyBones.Hips, HumanBodyBones.Spine, HumanBodyBones.Neck,
        HumanBodyBones.LeftShoulder, HumanBodyBones.LeftUpperArm, HumanBodyBones.LeftLowerArm,
        HumanBodyBones.RightShoulder, HumanBodyBones.RightUpperArm, HumanBodyBones.RightLowerArm,
        HumanBodyBones.LeftUpperLeg, HumanBodyBones.LeftLowerLeg, HumanBodyBones.LeftFoot,
        HumanBodyBones.RightUpperLeg, HumanBodyBones.RightLowerLeg, HumanBodyBones.RightFoot,
        HumanBodyBones.LeftHand,
        HumanBodyBones.LeftThumbProximal, HumanBodyBones.LeftThumbIntermediate, HumanBodyBones.LeftThumbDistal,
        HumanBodyBones.LeftIndexProximal, HumanBodyBones.LeftIndexIntermediate, HumanBodyBones.LeftIndexDistal,
        HumanBodyBones.LeftMiddleProximal, HumanBodyBones.LeftMiddleIntermediate, HumanBodyBones.LeftMiddleDistal,
        HumanBodyBones.LeftRingProximal, HumanBodyBones.LeftRingIntermediate, HumanBodyBones.LeftRingDistal,
        HumanBodyBones.LeftLittleProximal, HumanBodyBones.LeftLittleIntermediate, HumanBodyBones.LeftLittleDistal,
        HumanBodyBones.RightHand,
        HumanBodyBones.RightThumbProximal, HumanBodyBones.RightThumbIntermediate, HumanBodyBones.RightThumbDistal,
        HumanBodyBones.RightIndexProximal, HumanBodyBones.RightIndexIntermediate, HumanBodyBones.RightIndexDistal,
        HumanBodyBones.RightMiddleProximal, HumanBodyBones.RightMiddleIntermediate, HumanBodyBones.RightMiddleDistal,
        HumanBodyBones.RightRingProximal, HumanBodyBones.RightRingIntermediate, HumanBodyBones.RightRingDistal,
        HumanBodyBones.RightLittleProximal, HumanBodyBones.RightLittleIntermediate, HumanBodyBones.RightLittleDistal,
    };

    Session session_;
    Thread connector_;
    volatile bool connected_;
    volatile string connectError_;
    Frame frame_;
    readonly Transform[] bones_ = new Transform[Limits.NodeCount];
    readonly Quaternion[] restRelativeToRoot_ = new Quaternion[Limits.NodeCount];
    Vector3 hipsRestLocal_;
    bool haveOrigin_;
    Vector3 originUnity_;

    /// <summary>The newest frame (valid once Connected).</summary>
    public Frame CurrentFrame { get { return frame_; } }
    public bool Connected { get { return connected_; } }

    void Awake()
    {
        var animator = GetComponent<Animator>();
        for (int i = 0; i < Limits.NodeCount; ++i)
        {
            bones_[i] = animator.GetBoneTransform(kBones[i]);
            if (bones_[i] == null && kBones[i] == HumanBodyBones.Neck)
                bones_[i] = animator.GetBoneTransform(HumanBodyBones.Head);
            // The rest (T-pose) rotation relative to the root, captured before anything moves the avatar.
            if (bones_[i] != null)
                restRelativeToRoot_[i] = Quaternion.Inverse(transform.rotation) * bones_[i].rotation;
        }
        if (bones_[0] != null) hipsRestLocal_ = transform.InverseTransformPoint(bones_[0].position);
        frame_ = Frame.Create();
    }

    void OnEnable()
    {
        session_ = new Session();
        connected_ = false;
        connectError_ = null;
        // Connecting blocks for up to the find timeout: never on the main thread. Poll may run meanwhile.
        connector_ = new Thread(() =>
        {
            try
            {
                if (useSimulator)
                {
                    var sim = SimulatorConfig.Default();
                    sim.Motion = simulatorMotion;
                    sim.HoldTPoseS = simulatorHoldTPoseS;
                    session_.ConnectSimulator(sim);
                }
                else
                {
                    session_.Connect(device);
                }
                connected_ = true;
            }
            catch (Exception e)
            {
                // Every failure is reported on the main thread (Update): an exception escaping this thread would
                // end the process (or, in Unity, leave nothing but a log line while the avatar stays still).
                connectError_ = e.Message;
            }
        });
        connector_.IsBackground = true;
        connector_.Start();
    }

    void OnDisable()
    {
        // Dispose must be the last call on the session: wait for the connect to return first.
        if (connector_ != null) connector_.Join();
        connector_ = null;
        if (session_ != null) session_.Dispose();
        session_ = null;
        connected_ = false;
        haveOrigin_ = false;
    }

    void Update()
    {
        if (session_ == null) return;
        if (connectError_ != null)
        {
            Debug.LogError("imucap: " + connectError_);
            connectError_ = null;
        }
        LogMessage line;
        while (session_.NextLog(out line))
        {
            if (line.Level >= LogLevel.Warn) Debug.LogWarning("imucap " + line.Component + ": " + line.Text);
            else Debug.Log("imucap " + line.Component + ": " + line.Text);
        }
    }

    // After the Animator has written its pose, so that the suit wins.
    void LateUpdate()
    {
        if (session_ == null || !connected_) return;
        session_.Poll(ref frame_);
        if (frame_.FrameIndex == 0) return;

        Quaternion yaw = Quaternion.AngleAxis(yawOffsetDeg, Vector3.up);
        Quaternion root = transform.rotation;
        for (int i = 0; i < Limits.NodeCount; ++i)  // parents come before children
        {
            Transform bone = bones_[i];
            if (bone == null) continue;
            Quat d = Coordinates.SegmentRotation(frame_.SegmentAt(i).QWorldSegment);
            bone.rotation = root * yaw * new Quaternion(d.X, d.Y, d.Z, d.W) * restRelativeToRoot_[i];
        }

        if (applyRootPosition && bones_[0] != null)
        {
            Vec3 p = Coordinates.Position(frame_.RootM);
            Vector3 performer = new Vector3(p.X, p.Y, p.Z);
            if (!haveOrigin_)
            {
                // The hips move by the performer's motion since first seen (so the avatar's own proportions
                // keep its feet on its floor).
                originUnity_ = performer;
                haveOrigin_ = true;
            }
            Vector3 offset = yaw * (performer - originUnity_) * positionScale;
            bones_[0].position = transform.TransformPoint(hipsRestLocal_) + root * offset;
        }
    }

    // Buttons of a calibration UI can call these (control calls: quick, safe from the main thread once connected).
    public void CalibrateGyro() { if (connected_) session_.Calibrate(CalibrationStep.Gyro); }
    public void CalibrateMagnetometer() { if (connected_) session_.Calibrate(CalibrationStep.Mag); }
    public void CalibrateTPose() { if (connected_) session_.Calibrate(CalibrationStep.TPose); }
    public void CalibrateNPose() { if (connected_) session_.Calibrate(CalibrationStep.NPose); }
}
