"""The add-on's WebSocket client (imucap_blender/websocket.py) against a scripted server on a loopback socket: the
handshake it sends (Host, no Origin, a key whose accept it checks), masked client frames, a ping answered with a
masked pong of the same payload, a fragmented message joined, a close answered, a refused upgrade reported with the
server's status and text. Plain python3 (the module needs nothing from Blender)."""

import base64
import hashlib
import os
import socket
import struct
import sys
import threading
import unittest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "imucap_blender"))
import websocket  # noqa: E402


def server_frame(opcode, payload, fin=True):
    head = bytes([(0x80 if fin else 0) | opcode])
    n = len(payload)
    head += bytes([n]) if n < 126 else (bytes([126]) + struct.pack(">H", n))
    return head + payload


def read_client_frame(conn):
    def read(n):
        data = b""
        while len(data) < n:
            chunk = conn.recv(n - len(data))
            if not chunk:
                raise EOFError
            data += chunk
        return data
    first = read(2)
    n = first[1] & 0x7F
    masked = bool(first[1] & 0x80)
    if n == 126:
        n = struct.unpack(">H", read(2))[0]
    key = read(4) if masked else b""
    payload = read(n)
    if masked:
        payload = bytes(b ^ key[i % 4] for i, b in enumerate(payload))
    return first[0] & 0x0F, masked, payload


class Scripted:
    """Accepts one connection and runs `script(conn, request_text)` on it."""

    def __init__(self, script):
        self.listener = socket.socket()
        self.listener.bind(("127.0.0.1", 0))
        self.listener.listen(1)
        self.port = self.listener.getsockname()[1]
        self.script = script
        self.error = None
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self):
        conn, _ = self.listener.accept()
        try:
            request = b""
            while b"\r\n\r\n" not in request:
                request += conn.recv(4096)
            self.script(conn, request.decode("latin-1"))
        except Exception as e:  # reported by the test
            self.error = e
        finally:
            conn.close()
            self.listener.close()


def accept(conn, request):
    key = [l.split(":", 1)[1].strip() for l in request.split("\r\n") if l.lower().startswith("sec-websocket-key")][0]
    answer = base64.b64encode(hashlib.sha1((key + websocket.GUID).encode()).digest()).decode()
    conn.sendall(("HTTP/1.1 101 Switching Protocols\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                  "Sec-WebSocket-Accept: %s\r\n\r\n" % answer).encode())


class Client(unittest.TestCase):
    def test_handshake_frames_ping_fragments_and_close(self):
        seen = {}

        def script(conn, request):
            seen["request"] = request
            accept(conn, request)
            conn.sendall(server_frame(websocket.OP_TEXT, b'{"type": "description"}'))
            conn.sendall(server_frame(websocket.OP_PING, b"are you there"))
            seen["pong"] = read_client_frame(conn)
            conn.sendall(server_frame(websocket.OP_BINARY, b"IMSN" * 100, fin=False))
            conn.sendall(server_frame(websocket.OP_CONTINUATION, b"tail"))
            seen["command"] = read_client_frame(conn)
            conn.sendall(server_frame(websocket.OP_CLOSE, struct.pack(">H", 1001) + b"going away"))
            seen["close"] = read_client_frame(conn)

        server = Scripted(script)
        ws = websocket.WebSocket("127.0.0.1", server.port)
        self.assertEqual(ws.recv(), (websocket.OP_TEXT, '{"type": "description"}'))
        self.assertEqual(ws.recv(), (websocket.OP_BINARY, b"IMSN" * 100 + b"tail"))
        ws.send_text('{"command": "describe", "id": 1}')
        with self.assertRaises(websocket.Closed) as closed:
            ws.recv()
        self.assertEqual((closed.exception.code, closed.exception.reason), (1001, "going away"))
        server.thread.join(5)
        self.assertIsNone(server.error)
        request = seen["request"]
        self.assertIn("GET /ws HTTP/1.1\r\n", request)
        self.assertIn("\r\nHost: 127.0.0.1:%d\r\n" % server.port, request)
        self.assertNotIn("origin:", request.lower())
        self.assertEqual(seen["pong"], (websocket.OP_PONG, True, b"are you there"))
        self.assertEqual(seen["command"], (websocket.OP_TEXT, True, b'{"command": "describe", "id": 1}'))
        self.assertEqual(seen["close"], (websocket.OP_CLOSE, True, struct.pack(">H", 1001)))

    def test_a_refused_upgrade_says_why(self):
        def script(conn, request):
            conn.sendall(b"HTTP/1.1 403 Forbidden\r\nContent-Length: 28\r\n\r\nforbidden: foreign Host name")

        server = Scripted(script)
        with self.assertRaises(websocket.WebSocketError) as refused:
            websocket.WebSocket("127.0.0.1", server.port)
        self.assertIn("403", str(refused.exception))
        self.assertIn("foreign Host name", str(refused.exception))

    def test_a_wrong_accept_key_is_refused(self):
        def script(conn, request):
            conn.sendall(b"HTTP/1.1 101 Switching Protocols\r\nSec-WebSocket-Accept: bogus\r\n\r\n")

        server = Scripted(script)
        with self.assertRaises(websocket.WebSocketError):
            websocket.WebSocket("127.0.0.1", server.port)

    def test_masking_and_lengths(self):
        key = b"\x01\x02\x03\x04"
        for n in (0, 5, 125, 126, 65535, 65536):
            payload = os.urandom(n)
            frame = websocket.encode_frame(websocket.OP_BINARY, payload, key=key)
            self.assertEqual(frame[0], 0x82)
            self.assertTrue(frame[1] & 0x80)
            header = 2 + (0 if n < 126 else 2 if n < 65536 else 8)
            self.assertEqual(frame[header:header + 4], key)
            unmasked = bytes(b ^ key[i % 4] for i, b in enumerate(frame[header + 4:]))
            self.assertEqual(unmasked, payload)
        self.assertEqual(websocket.host_header("::1", 8080), "[::1]:8080")


if __name__ == "__main__":
    unittest.main()
