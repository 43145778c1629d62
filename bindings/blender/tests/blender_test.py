"""The Blender add-on in headless Blender against the built command line (docs/blender.md, "Tests").

  python3 blender_test.py --mode live|import --blender BLENDER --imucap IMUCAP --library LIBIMUCAP --zip ZIP --out DIR

live: `imucap demo --port 0` in a fresh folder; Blender installs the add-on from the zip, connects, waits for the
      demo's calibration, compares the bones with the snapshots, records keyframes and renders DIR/blender_live.png
      (check_live.py).
import: `imucap sim` + `imucap record` (3 s of builtin:idle on a free loopback port), `imucap export --csv`; Blender
      imports the recording and compares the keyframes with the CSV's re-solve (check_import.py).
Exit codes: 0 passed, 1 failed, 77 skipped (no Blender).
"""

import argparse
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time

SKIP = 77
HERE = os.path.dirname(os.path.abspath(__file__))


def free_udp_port():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Child:
    """A process whose output is collected by a thread (it never blocks on a full pipe)."""

    def __init__(self, args, cwd, env=None):
        self.args = args
        self.output = ""
        self.proc = subprocess.Popen(args, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, text=True, errors="replace")
        self._thread = threading.Thread(target=self._collect, daemon=True)
        self._thread.start()

    def _collect(self):
        for line in self.proc.stdout:
            self.output += line

    def wait_for(self, pattern, timeout_s):
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            match = re.search(pattern, self.output)
            if match:
                return match
            if self.proc.poll() is not None:
                time.sleep(0.2)
                match = re.search(pattern, self.output)
                if match:
                    return match
                raise RuntimeError("%s exited (%d):\n%s" % (self.args[:2], self.proc.returncode, self.output))
            time.sleep(0.05)
        raise RuntimeError("timed out after %d s waiting for /%s/ from %s:\n%s" % (timeout_s, pattern, self.args[:2],
                                                                                  self.output))

    def stop(self, sig=signal.SIGINT, timeout_s=30):
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout_s)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._thread.join(5)
        return self.proc.returncode


def run_blender(args, script, script_args, work, timeout_s):
    """Headless Blender with its own user folders (the add-on is installed there, not in the user's)."""
    env = dict(os.environ)
    env["BLENDER_USER_CONFIG"] = os.path.join(work, "blender-config")
    env["BLENDER_USER_SCRIPTS"] = os.path.join(work, "blender-scripts")
    env["IMUCAP_LIBRARY"] = args.library
    command = [args.blender, "-b", "--factory-startup", "--python-exit-code", "1", "--python",
               os.path.join(HERE, script), "--", "--zip", args.zip, "--out", args.out] + script_args
    began = time.monotonic()
    try:
        done = subprocess.run(command, cwd=work, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                              text=True, errors="replace", timeout=timeout_s)
        output, code = done.stdout, done.returncode
    except subprocess.TimeoutExpired as e:
        output, code = (e.stdout or b"").decode("utf-8", "replace") if isinstance(e.stdout, bytes) else \
            (e.stdout or ""), 1
        output += "\nblender: timed out after %d s\n" % timeout_s
    print(output)
    print("blender: exit %d after %.1f s" % (code, time.monotonic() - began))
    return code


def live(args, work):
    demo = Child([args.imucap, "demo", "--port", "0", "--no-browser-hint", "--duration", "600"], work)
    try:
        port = int(demo.wait_for(r"serving http://127\.0\.0\.1:(\d+)/", 60).group(1))
        code = run_blender(args, "check_live.py", ["--port", str(port)], work, 240)
    finally:
        exited = demo.stop()
        with open(os.path.join(args.out, "demo.log"), "w") as log:
            log.write(demo.output)
    if exited != 0:
        print("FAIL imucap demo ended with %s on Ctrl-C" % exited)
        return 1
    return code


def import_(args, work):
    port = free_udp_port()
    rec = os.path.join(work, "take.imucap")
    csv = os.path.join(work, "take.csv")
    sim = Child([args.imucap, "sim", "--rate", "200", "--no-broadcast", "--discovery-port", str(port), "--id",
                 "0x1A2B3C4D", "--no-flash", "--motion", "builtin:idle"], work)
    try:
        record = subprocess.run([args.imucap, "record", rec, "--device", "0x1A2B3C4D", "--discovery-port", str(port),
                                 "--find-timeout", "30", "--duration", "3"], cwd=work, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True, timeout=120)
    finally:
        sim.stop(signal.SIGTERM)
    print(record.stdout)
    if record.returncode != 0:
        print("FAIL imucap record exited %d" % record.returncode)
        return 1
    export = subprocess.run([args.imucap, "export", rec, "--csv", csv], cwd=work, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, timeout=120)
    print(export.stdout)
    if export.returncode != 0:
        print("FAIL imucap export exited %d" % export.returncode)
        return 1
    return run_blender(args, "check_import.py", ["--recording", rec, "--csv", csv], work, 180)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--mode", choices=("live", "import"), required=True)
    parser.add_argument("--blender", default="")
    parser.add_argument("--imucap", required=True)
    parser.add_argument("--library", required=True)
    parser.add_argument("--zip", required=True)
    parser.add_argument("--out", required=True)
    args = parser.parse_args()
    if not args.blender or not os.path.exists(args.blender):
        print("SKIP: Blender not found (%s); install Debian's 'blender' (scripts/bootstrap does) to run this test"
              % (args.blender or "no blender on PATH"))
        return SKIP
    for what in ("imucap", "library", "zip"):
        if not os.path.exists(getattr(args, what)):
            print("FAIL --%s %s does not exist" % (what, getattr(args, what)))
            return 1
    os.makedirs(args.out, exist_ok=True)
    work = tempfile.mkdtemp(prefix="imucap-blender-")
    try:
        return live(args, work) if args.mode == "live" else import_(args, work)
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
