// UnityEngine.cs: a stand-in for the few UnityEngine types that the Humanoid sample (Samples~/Humanoid) and the tests
// use, so that Mono's mcs can compile the sample outside Unity. It is not Unity: only the members the sample calls
// exist, with the same names and signatures. Quaternion and Vector3 follow Unity's documented arithmetic (Hamilton
// product, v' = q v q^-1, AngleAxis in degrees) because the tests compute with them; the components hold no scene.
// Compiled as its own assembly (UnityEngine.dll) in the test build only; never part of the package.

using System;

namespace UnityEngine
{
    public struct Vector3
    {
        public float x, y, z;

        public Vector3(float x, float y, float z)
        {
            this.x = x;
            this.y = y;
            this.z = z;
        }

        public static Vector3 zero { get { return new Vector3(0f, 0f, 0f); } }
        public static Vector3 right { get { return new Vector3(1f, 0f, 0f); } }
        public static Vector3 left { get { return new Vector3(-1f, 0f, 0f); } }
        public static Vector3 up { get { return new Vector3(0f, 1f, 0f); } }
        public static Vector3 down { get { return new Vector3(0f, -1f, 0f); } }
        public static Vector3 forward { get { return new Vector3(0f, 0f, 1f); } }
        public static Vector3 back { get { return new Vector3(0f, 0f, -1f); } }

        public static Vector3 operator +(Vector3 a, Vector3 b) { return new Vector3(a.x + b.x, a.y + b.y, a.z + b.z); }
        public static Vector3 operator -(Vector3 a, Vector3 b) { return new Vector3(a.x - b.x, a.y - b.y, a.z - b.z); }
        public static Vector3 operator *(Vector3 a, float d) { return new Vector3(a.x * d, a.y * d, a.z * d); }
        public static Vector3 operator *(float d, Vector3 a) { return new Vector3(a.x * d, a.y * d, a.z * d); }

        public static float Distance(Vector3 a, Vector3 b)
        {
            Vector3 d = a - b;
            return (float)Math.Sqrt(d.x * d.x + d.y * d.y + d.z * d.z);
        }

        public override string ToString() { return "(" + x + ", " + y + ", " + z + ")"; }
    }

    /// <summary>Unity's quaternion: components x, y, z, w (w last), the same Hamilton algebra as everywhere; Unity's
    /// left-handedness is only in how its axes are drawn, not in the arithmetic.</summary>
    public struct Quaternion
    {
        public float x, y, z, w;

        public Quaternion(float x, float y, float z, float w)
        {
            this.x = x;
            this.y = y;
            this.z = z;
            this.w = w;
        }

        public static Quaternion identity { get { return new Quaternion(0f, 0f, 0f, 1f); } }

        /// <summary>A rotation of angle degrees about axis (normalised here, as Unity does).</summary>
        public static Quaternion AngleAxis(float angle, Vector3 axis)
        {
            double n = Math.Sqrt((double)axis.x * axis.x + (double)axis.y * axis.y + (double)axis.z * axis.z);
            if (n < 1e-12) return identity;
            double half = angle * Math.PI / 360.0;
            double s = Math.Sin(half) / n;
            return new Quaternion((float)(axis.x * s), (float)(axis.y * s), (float)(axis.z * s), (float)Math.Cos(half));
        }

        public static Quaternion Inverse(Quaternion q)
        {
            float n = q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w;
            return new Quaternion(-q.x / n, -q.y / n, -q.z / n, q.w / n);
        }

        /// <summary>The angle between two rotations, degrees.</summary>
        public static float Angle(Quaternion a, Quaternion b)
        {
            double dot = Math.Abs((double)a.x * b.x + (double)a.y * b.y + (double)a.z * b.z + (double)a.w * b.w);
            return (float)(2.0 * Math.Acos(Math.Min(1.0, dot)) * 180.0 / Math.PI);
        }

        /// <summary>lhs * rhs: rhs first, then lhs.</summary>
        public static Quaternion operator *(Quaternion a, Quaternion b)
        {
            return new Quaternion(
                a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
                a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
                a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w,
                a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z);
        }

        /// <summary>The point v rotated by q.</summary>
        public static Vector3 operator *(Quaternion q, Vector3 v)
        {
            // v + 2 w (u x v) + 2 u x (u x v), u the vector part.
            float tx = 2f * (q.y * v.z - q.z * v.y);
            float ty = 2f * (q.z * v.x - q.x * v.z);
            float tz = 2f * (q.x * v.y - q.y * v.x);
            return new Vector3(v.x + q.w * tx + (q.y * tz - q.z * ty),
                               v.y + q.w * ty + (q.z * tx - q.x * tz),
                               v.z + q.w * tz + (q.x * ty - q.y * tx));
        }

        public override string ToString() { return "(" + x + ", " + y + ", " + z + ", " + w + ")"; }
    }

    public static class Debug
    {
        public static void Log(object message) { Console.Error.WriteLine(message); }
        public static void LogWarning(object message) { Console.Error.WriteLine("warning: " + message); }
        public static void LogError(object message) { Console.Error.WriteLine("error: " + message); }
    }

    public class Object
    {
    }

    /// <summary>A component of a game object. The stand-in has no game objects: a component owns its transform and
    /// finds only the components it was given (UnityEngineStandIn.Scene.Attach).</summary>
    public class Component : Object
    {
        internal Transform transform_;
        internal Component[] siblings_ = new Component[0];

        public Transform transform { get { return transform_; } }

        public T GetComponent<T>()
        {
            foreach (Component c in siblings_)
                if (c is T) return (T)(object)c;
            return default(T);
        }
    }

    public class Behaviour : Component
    {
    }

    public class MonoBehaviour : Behaviour
    {
    }

    /// <summary>World-space pose only (no hierarchy, no scale): what the sample reads and writes.</summary>
    public class Transform : Component
    {
        public Vector3 position;
        public Quaternion rotation = Quaternion.identity;

        public Transform() { transform_ = this; }

        public Vector3 TransformPoint(Vector3 local) { return position + rotation * local; }
        public Vector3 InverseTransformPoint(Vector3 world) { return Quaternion.Inverse(rotation) * (world - position); }
    }

    /// <summary>The bones the sample maps (Unity's own values).</summary>
    public enum HumanBodyBones
    {
        Hips = 0, LeftUpperLeg = 1, RightUpperLeg = 2, LeftLowerLeg = 3, RightLowerLeg = 4, LeftFoot = 5, RightFoot = 6,
        Spine = 7, Neck = 9, Head = 10, LeftShoulder = 11, RightShoulder = 12, LeftUpperArm = 13, RightUpperArm = 14,
        LeftLowerArm = 15, RightLowerArm = 16, LeftHand = 17, RightHand = 18,
        LeftThumbProximal = 24, LeftThumbIntermediate = 25, LeftThumbDistal = 26,
        LeftIndexProximal = 27, LeftIndexIntermediate = 28, LeftIndexDistal = 29,
        LeftMiddleProximal = 30, LeftMiddleIntermediate = 31, LeftMiddleDistal = 32,
        LeftRingProximal = 33, LeftRingIntermediate = 34, LeftRingDistal = 35,
        LeftLittleProximal = 36, LeftLittleIntermediate = 37, LeftLittleDistal = 38,
        RightThumbProximal = 39, RightThumbIntermediate = 40, RightThumbDistal = 41,
        RightIndexProximal = 42, RightIndexIntermediate = 43, RightIndexDistal = 44,
        RightMiddleProximal = 45, RightMiddleIntermediate = 46, RightMiddleDistal = 47,
        RightRingProximal = 48, RightRingIntermediate = 49, RightRingDistal = 50,
        RightLittleProximal = 51, RightLittleIntermediate = 52, RightLittleDistal = 53,
    }

    /// <summary>An Animator with a Humanoid avatar: the bones it was given (UnityEngineStandIn.Scene.SetBone).</summary>
    public class Animator : Behaviour
    {
        internal readonly System.Collections.Generic.Dictionary<HumanBodyBones, Transform> bones_ =
            new System.Collections.Generic.Dictionary<HumanBodyBones, Transform>();

        public Transform GetBoneTransform(HumanBodyBones bone)
        {
            Transform t;
            return bones_.TryGetValue(bone, out t) ? t : null;
        }
    }

    [AttributeUsage(AttributeTargets.Class, AllowMultiple = true)]
    public sealed class RequireComponent : Attribute
    {
        public RequireComponent(Type requiredComponent) { m_Type0 = requiredComponent; }
        public Type m_Type0;
    }

    [AttributeUsage(AttributeTargets.Field)]
    public class PropertyAttribute : Attribute
    {
    }

    public class TooltipAttribute : PropertyAttribute
    {
        public TooltipAttribute(string tooltip) { this.tooltip = tooltip; }
        public readonly string tooltip;
    }
}

namespace UnityEngineStandIn
{
    using UnityEngine;

    /// <summary>What Unity's scene would do: put components on one game object and give an Animator its bones.</summary>
    public static class Scene
    {
        public static void Attach(Transform root, params Component[] components)
        {
            var all = new Component[components.Length + 1];
            all[0] = root;
            components.CopyTo(all, 1);
            foreach (Component c in all)
            {
                c.transform_ = root;
                c.siblings_ = all;
            }
        }

        public static void SetBone(Animator animator, HumanBodyBones bone, Transform transform)
        {
            animator.bones_[bone] = transform;
        }
    }
}
