"""The Python binding against the real libimucap.so: the Structures match the C layout, errors raise, and a session
on the built-in simulator calibrates (gyroscope, T-pose) and reads moving poses, and a recording is re-solved.

Run by CTest with IMUCAP_LIBRARY set to the built library: python3 test_imucap.py -v
"""

import ctypes
import math
import os
import random
import sys
import tempfile
import time
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import imucap  # noqa: E402


def angle_deg(a, b):
    dot = abs(a.w * b.w + a.x * b.x + a.y * b.y + a.z * b.z)
    return 2.0 * math.degrees(math.acos(min(1.0, dot)))


def poll_until(session, frame, done, timeout_s=30.0):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if session.poll(frame) and done(frame):
            return True
        for level, component, text in session.logs():
            if level >= imucap.LOG_WARN:
                print("  log %s: %s" % (component, text), file=sys.stderr)
        time.sleep(0.01)
    return False


class Layout(unittest.TestCase):
    def test_every_structure_has_the_library_size(self):
        imucap.check_abi()
        self.assertEqual(ctypes.sizeof(imucap.Frame), 8112)
        self.assertEqual(imucap.Frame.segments.offset, 64)
        self.assertEqual(imucap.Frame.hands.offset, 2884)
        self.assertEqual(imucap.Frame.objects.offset, 3060)
        self.assertEqual(imucap.Frame.hardware.offset, 7416)
        self.assertEqual(imucap.Frame.calibration.offset, 7504)
        self.assertEqual(imucap.Frame.recording.offset, 7672)
        self.assertEqual(imucap.Hand.palm_m.offset, 76)
        self.assertEqual(imucap.SimulatorConfig.seed.offset, 8)

    def test_nodes(self):
        self.assertEqual(imucap.node_count(), 47)
        self.assertEqual(imucap.node_name(0), "pelvis")
        self.assertEqual(imucap.node_name(46), "right_little_distal")
        self.assertIsNone(imucap.node_name(47))
        self.assertEqual(imucap.node_parent(0), -1)
        self.assertEqual(imucap.node_find("left_forearm"), 5)
        for i in range(1, 47):
            self.assertLess(imucap.node_parent(i), i)
        with self.assertRaises(imucap.ImucapError) as raised:
            imucap.node_find("tail")
        self.assertEqual(raised.exception.code, imucap.ERROR_NOT_FOUND)

    def test_unity_conversions_agree_with_the_library(self):
        lib = imucap._lib()
        rng = random.Random(3)
        for _ in range(100):
            q = [rng.uniform(-1, 1) for _ in range(4)]
            n = math.sqrt(sum(c * c for c in q))
            q = imucap.Quat(*[c / n for c in q])
            native = imucap.Quat()
            lib.imucap_unity_segment_rotation(ctypes.byref(q), ctypes.byref(native))
            mine = imucap.Quat(*imucap.unity_segment_rotation(q.tuple()))
            self.assertLess(angle_deg(native, mine), 0.1)  # degrees; float components
            lib.imucap_unity_rotation(ctypes.byref(q), ctypes.byref(native))
            self.assertLess(angle_deg(native, imucap.Quat(*imucap.unity_rotation(q.tuple()))), 0.1)
        self.assertEqual(imucap.unity_position((1.0, 2.0, 3.0)), (1.0, 3.0, 2.0))


class Errors(unittest.TestCase):
    def test_negative_codes_raise_with_the_detail(self):
        with imucap.Session() as session:
            with self.assertRaises(imucap.ImucapError) as raised:
                session.calibrate(imucap.CALIBRATION_GYRO)
            self.assertEqual(raised.exception.code, imucap.ERROR_STATE)
            self.assertIn("not connected", raised.exception.detail)
            with self.assertRaises(imucap.ImucapError) as raised:
                session.calibrate(9)
            self.assertEqual(raised.exception.code, imucap.ERROR_INVALID_ARGUMENT)
            with self.assertRaises(imucap.ImucapError) as raised:
                session.connect_simulator(motion="builtin:moonwalk")
            self.assertEqual(raised.exception.code, imucap.ERROR_NOT_FOUND)
            self.assertIn("moonwalk", raised.exception.detail)
            frame = imucap.Frame.new()
            frame.struct_size = 12
            with self.assertRaises(imucap.ImucapError) as raised:
                session.poll(frame)
            self.assertEqual(raised.exception.code, imucap.ERROR_ABI_MISMATCH)
            frame = imucap.Frame.new()
            self.assertFalse(session.poll(frame))
            self.assertEqual(frame.hardware.phase, imucap.LINK_STOPPED)
        with self.assertRaises(imucap.ImucapError) as raised:
            imucap.Session(sample_rate_hz=333)
        self.assertEqual(raised.exception.code, imucap.ERROR_INVALID_ARGUMENT)

    def test_a_closed_session_refuses_calls(self):
        session = imucap.Session()
        session.close()
        session.close()
        with self.assertRaises(ValueError):
            session.disconnect()


class Simulator(unittest.TestCase):
    def calibrate(self, session, frame, step):
        session.calibrate(step)
        finished = poll_until(session, frame, lambda f: f.calibration.step == step and f.calibration.phase in (
            imucap.CALIBRATION_DONE, imucap.CALIBRATION_FAILED))
        self.assertTrue(finished, "calibration step %d did not finish" % step)
        self.assertEqual(frame.calibration.phase, imucap.CALIBRATION_DONE, frame.calibration.message)

    def test_calibrates_and_reads_moving_poses(self):
        hold_s = 9.0
        with imucap.Session() as session:
            session.connect_simulator(hold_tpose_s=hold_s, seed=13)
            frame = imucap.Frame.new()
            self.assertTrue(poll_until(session, frame, lambda f: f.frame_index > 0, 20.0))
            self.assertEqual(frame.hardware.phase, imucap.LINK_STREAMING)
            self.assertEqual(frame.hardware.device_name, "imucap-builtin-sim")
            self.assertEqual(frame.hardware.sample_rate_hz, 200)

            self.calibrate(session, frame, imucap.CALIBRATION_GYRO)
            self.calibrate(session, frame, imucap.CALIBRATION_TPOSE)
            self.assertEqual(frame.calibration.aligned, 1)
            self.assertLess(frame.time_us, hold_s * 1e6)
            print("calibrated by %.2f s of session time" % (frame.time_us * 1e-6), file=sys.stderr)

            moving_from_us = (hold_s + 1.5) * 1e6
            self.assertTrue(poll_until(session, frame, lambda f: f.time_us >= moving_from_us))
            first = [imucap.Quat(*s.q_world_segment.tuple()) for s in frame.segments]
            for s in frame.segments:
                self.assertTrue(s.flags & imucap.SEGMENT_ALIGNED)
                q = s.q_world_segment
                self.assertAlmostEqual(math.sqrt(q.w ** 2 + q.x ** 2 + q.y ** 2 + q.z ** 2), 1.0, places=3)
            self.assertGreater(frame.segments[imucap.NODE_HEAD].joint_m.z, frame.root_m.z + 0.3)
            later_us = frame.time_us + 1000000
            self.assertTrue(poll_until(session, frame, lambda f: f.time_us >= later_us))
            angles = [angle_deg(a, s.q_world_segment) for a, s in zip(first, frame.segments)]
            moved = sum(1 for a in angles if a > 2.0)
            print("over 1 s, %d of 47 segments turned by more than 2 deg (largest %.1f deg)" % (moved, max(angles)),
                  file=sys.stderr)
            self.assertGreaterEqual(moved, 20)
            self.assertGreater(max(angles), 10.0)
            self.assertEqual(frame.hands[imucap.HAND_LEFT].present, 1)

            stats = session.stats()
            self.assertGreater(stats.frames_solved, 1000)
            self.assertGreater(stats.polls, 0)
            session.disconnect()
            self.assertFalse(session.poll(frame))
            self.assertEqual(frame.hardware.phase, imucap.LINK_STOPPED)

    def test_a_tracker_pose_places_a_glove_of_a_hands_only_suit(self):
        with imucap.Session() as session:
            with self.assertRaises(imucap.ImucapError) as raised:
                session.set_hand_pose(imucap.HAND_LEFT, (0.0, 0.5, 1.2))
            self.assertEqual(raised.exception.code, imucap.ERROR_STATE)
            session.connect_simulator(configuration=imucap.CONFIGURATION_HANDS)
            frame = imucap.Frame.new()
            self.assertTrue(poll_until(session, frame, lambda f: f.frame_index > 0, 20.0))
            self.assertEqual(frame.hardware.nodes_ok, 32)
            hand = frame.segments[imucap.NODE_RIGHT_HAND]
            self.assertTrue(hand.flags & imucap.SEGMENT_DRIVEN)
            self.assertTrue(hand.flags & imucap.SEGMENT_PLACED)
            self.assertFalse(hand.flags & imucap.SEGMENT_TRACKED)
            with self.assertRaises(imucap.ImucapError) as raised:
                session.set_hand_pose(5, (0.0, 0.5, 1.2))
            self.assertEqual(raised.exception.code, imucap.ERROR_INVALID_ARGUMENT)
            with self.assertRaises(imucap.ImucapError) as raised:
                session.set_hand_pose(imucap.HAND_RIGHT, (0.0, 0.5, 1.2), (0.0, 0.0, 0.0, 0.0))
            self.assertEqual(raised.exception.code, imucap.ERROR_INVALID_ARGUMENT)

            wrist = (0.2, 0.6, 1.25)
            turn = (math.cos(0.4), 0.0, math.sin(0.4), 0.0)  # 0.8 rad about north
            session.set_hand_pose(imucap.HAND_RIGHT, wrist, turn)
            self.assertTrue(poll_until(session, frame, lambda f: f.segments[imucap.NODE_RIGHT_HAND].flags &
                                       imucap.SEGMENT_TRACKED, 10.0))
            hand = frame.segments[imucap.NODE_RIGHT_HAND]
            for got, want in zip(hand.joint_m.tuple(), wrist):
                self.assertAlmostEqual(got, want, places=5)
            self.assertLess(angle_deg(hand.q_world_segment, imucap.Quat(*turn)), 0.1)
            session.clear_hand_pose(imucap.HAND_RIGHT)
            self.assertTrue(poll_until(session, frame, lambda f: not f.segments[imucap.NODE_RIGHT_HAND].flags &
                                       imucap.SEGMENT_TRACKED, 10.0))
            self.assertTrue(frame.segments[imucap.NODE_RIGHT_HAND].flags & imucap.SEGMENT_PLACED)

    def test_records_and_loads_a_scene(self):
        scene = ('{"gravity": false, "objects": [{"id": "ball", "shape": {"type": "sphere", "radius_m": 0.05}, '
                 '"position_m": [0.5, 0.5, 1.0], "tags": ["grabbable"]}]}')
        with tempfile.TemporaryDirectory() as tmp, imucap.Session() as session:
            path = os.path.join(tmp, "take.imucap")
            session.load_scene(scene)
            session.connect_simulator(motion="builtin:spin", sample_rate_hz=400)
            session.start_recording(path)
            frame = imucap.Frame.new()
            self.assertTrue(poll_until(session, frame, lambda f: f.recording.frames >= 200))
            self.assertEqual(frame.object_count, 1)
            self.assertEqual(frame.objects[0].id, "ball")
            self.assertTrue(frame.objects[0].flags & imucap.OBJECT_GRABBABLE)
            self.assertEqual(frame.recording.path, path)
            session.stop_recording()
            self.assertGreater(os.path.getsize(path), 0)
            with self.assertRaises(imucap.ImucapError) as raised:
                session.stop_recording()
            self.assertEqual(raised.exception.code, imucap.ERROR_STATE)

            with imucap.Replay(path) as replay:
                times = [(frame.frame_index, frame.time_us, frame.hardware.phase, frame.object_count)
                         for frame in replay]
            self.assertGreaterEqual(len(times), 200)
            self.assertEqual([t[0] for t in times], list(range(1, len(times) + 1)))
            self.assertTrue(all(b[1] > a[1] for a, b in zip(times, times[1:])))
            self.assertTrue(all(t[2] == imucap.LINK_REPLAY and t[3] == 1 for t in times))

    def test_a_replay_of_a_missing_file_raises(self):
        with self.assertRaises(imucap.ImucapError) as raised:
            imucap.Replay("/nonexistent/take.imucap")
        self.assertEqual(raised.exception.code, imucap.ERROR_NOT_FOUND)
        self.assertIn("take.imucap", raised.exception.detail)


if __name__ == "__main__":
    unittest.main()
