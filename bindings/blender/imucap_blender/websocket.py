"""A small WebSocket client (RFC 6455) on the standard library, for `imucap serve` / `imucap demo`.

Client side only, as the server's rules ask (docs/security.md): the handshake names the server in its Host header
and sends no Origin (a tool, not a web page); every frame the client sends is masked with a fresh random key; pings
are answered with pongs carrying the same payload; a close is answered and ends the connection. Messages may come in
fragments; a message larger than `max_message_bytes` ends the connection (the server's own messages are a few KiB).
"""

import base64
import hashlib
import os
import socket
import struct
import threading

GUID = "258EAFA5-E914-47DA-95CA-C5AB0DC85B11"

OP_CONTINUATION, OP_TEXT, OP_BINARY = 0x0, 0x1, 0x2
OP_CLOSE, OP_PING, OP_PONG = 0x8, 0x9, 0xA


class WebSocketError(Exception):
    pass


class Closed(WebSocketError):
    """The peer closed the connection (code and reason from its close frame, or 1006 without one)."""

    def __init__(self, code=1006, reason=""):
        self.code = code
        self.reason = reason
        super().__init__("closed (%d%s)" % (code, ": " + reason if reason else ""))


def host_header(host, port):
    """The Host header's value: an IPv6 literal in brackets, then the port."""
    return ("[%s]:%d" % (host, port)) if ":" in host else ("%s:%d" % (host, port))


def accept_key(key):
    return base64.b64encode(hashlib.sha1((key + GUID).encode("ascii")).digest()).decode("ascii")


def mask(payload, key):
    """payload XOR the 4-byte key, repeated (RFC 6455 5.3)."""
    if not payload:
        return b""
    n = len(payload)
    repeated = (key * (n // 4 + 1))[:n]
    return (int.from_bytes(payload, "little") ^ int.from_bytes(repeated, "little")).to_bytes(n, "little")


def encode_frame(opcode, payload, fin=True, key=None):
    """One client frame: FIN, opcode, the mask bit set, the length in 7, 16 or 64 bits, the key, the masked
    payload."""
    key = os.urandom(4) if key is None else key
    head = bytearray([(0x80 if fin else 0) | opcode])
    n = len(payload)
    if n < 126:
        head.append(0x80 | n)
    elif n < 65536:
        head.append(0x80 | 126)
        head += struct.pack(">H", n)
    else:
        head.append(0x80 | 127)
        head += struct.pack(">Q", n)
    return bytes(head) + key + mask(payload, key)


class WebSocket:
    """A connected client. recv() is for one reader thread; send_text() and close() may be called from any
    thread (sends are serialised)."""

    def __init__(self, host, port, path="/ws", timeout_s=5.0, max_message_bytes=16 << 20):
        self.max_message_bytes = max_message_bytes
        self._send_lock = threading.Lock()
        self._buffer = b""
        self._closed = False
        self._sock = socket.create_connection((host, port), timeout=timeout_s)
        try:
            self._handshake(host, port, path)
        except BaseException:
            self._sock.close()
            raise

    # ---------------------------------------------------------------------------------------------- handshake

    def _handshake(self, host, port, path):
        key = base64.b64encode(os.urandom(16)).decode("ascii")
        request = ("GET %s HTTP/1.1\r\n"
                   "Host: %s\r\n"
                   "Upgrade: websocket\r\n"
                   "Connection: Upgrade\r\n"
                   "Sec-WebSocket-Key: %s\r\n"
                   "Sec-WebSocket-Version: 13\r\n"
                   "User-Agent: imucap-blender\r\n"
                   "\r\n") % (path, host_header(host, port), key)
        self._sock.sendall(request.encode("ascii"))
        while b"\r\n\r\n" not in self._buffer:
            if len(self._buffer) > 16384:
                raise WebSocketError("the server's handshake answer is too long")
            chunk = self._sock.recv(4096)
            if not chunk:
                raise WebSocketError("the server closed the connection during the handshake")
            self._buffer += chunk
        head, self._buffer = self._buffer.split(b"\r\n\r\n", 1)
        lines = head.decode("latin-1").split("\r\n")
        status = lines[0].split(" ", 2)
        if len(status) < 2 or status[1] != "101":
            # The server says why (403: a foreign Host or Origin; 503: every viewer place taken).
            body = self._buffer.decode("utf-8", "replace").strip()
            raise WebSocketError("the server refused the connection: %s%s" % (
                lines[0], (" (" + body[:200] + ")") if body else ""))
        headers = {}
        for line in lines[1:]:
            name, _, value = line.partition(":")
            headers[name.strip().lower()] = value.strip()
        if headers.get("sec-websocket-accept") != accept_key(key):
            raise WebSocketError("the server's Sec-WebSocket-Accept does not match the key")

    # ---------------------------------------------------------------------------------------------- reading

    def settimeout(self, seconds):
        self._sock.settimeout(seconds)

    def _read(self, n):
        while len(self._buffer) < n:
            chunk = self._sock.recv(max(65536, n - len(self._buffer)))
            if not chunk:
                raise Closed()
            self._buffer += chunk
        data, self._buffer = self._buffer[:n], self._buffer[n:]
        return data

    def _read_frame(self):
        """(fin, opcode, payload). A timeout before the frame's first bytes passes through as socket.timeout (and
        nothing is consumed); once a frame has begun, its rest must follow within 5 s."""
        first = self._read(2)
        timeout = self._sock.gettimeout()
        self._sock.settimeout(5.0)
        try:
            fin, opcode = bool(first[0] & 0x80), first[0] & 0x0F
            if first[0] & 0x70:
                raise WebSocketError("a frame with reserved bits set (no extension was agreed)")
            if first[1] & 0x80:
                raise WebSocketError("a masked frame from the server (RFC 6455 5.1)")
            n = first[1] & 0x7F
            if n == 126:
                n = struct.unpack(">H", self._read(2))[0]
            elif n == 127:
                n = struct.unpack(">Q", self._read(8))[0]
            if n > self.max_message_bytes:
                raise WebSocketError("a frame of %d bytes (at most %d)" % (n, self.max_message_bytes))
            return fin, opcode, self._read(n)
        except socket.timeout:
            raise WebSocketError("a frame stopped arriving halfway") from None
        finally:
            self._sock.settimeout(timeout)

    def recv(self):
        """The next message as (opcode, payload): OP_TEXT (str) or OP_BINARY (bytes). Pings are answered on the
        way. Raises Closed when the server closes, socket.timeout when nothing came within the socket's timeout."""
        parts, kind, size = [], None, 0
        while True:
            try:
                fin, opcode, payload = self._read_frame()
            except socket.timeout:
                if parts:
                    raise WebSocketError("a fragmented message stopped arriving halfway") from None
                raise
            if opcode == OP_PING:
                self._send(OP_PONG, payload)
                continue
            if opcode == OP_PONG:
                continue
            if opcode == OP_CLOSE:
                code = struct.unpack(">H", payload[:2])[0] if len(payload) >= 2 else 1005
                reason = payload[2:].decode("utf-8", "replace")
                try:
                    self._send(OP_CLOSE, payload[:2])
                except OSError:
                    pass
                self._shutdown()
                raise Closed(code, reason)
            if opcode in (OP_TEXT, OP_BINARY):
                if kind is not None:
                    raise WebSocketError("a new message began inside a fragmented one")
                kind = opcode
            elif opcode != OP_CONTINUATION or kind is None:
                raise WebSocketError("unexpected opcode %d" % opcode)
            size += len(payload)
            if size > self.max_message_bytes:
                raise WebSocketError("a message of more than %d bytes" % self.max_message_bytes)
            parts.append(payload)
            if fin:
                data = b"".join(parts)
                return (OP_TEXT, data.decode("utf-8")) if kind == OP_TEXT else (OP_BINARY, data)

    # ---------------------------------------------------------------------------------------------- sending

    def _send(self, opcode, payload):
        frame = encode_frame(opcode, payload)
        with self._send_lock:
            if self._closed:
                raise Closed(1000, "closed by this side")
            self._sock.sendall(frame)

    def send_text(self, text):
        self._send(OP_TEXT, text.encode("utf-8"))

    def ping(self, payload=b""):
        self._send(OP_PING, payload)

    def close(self, code=1000, reason=""):
        """Sends a close frame (once) and closes the socket; the server's answer is not waited for."""
        try:
            self._send(OP_CLOSE, struct.pack(">H", code) + reason.encode("utf-8")[:120])
        except (OSError, Closed):
            pass
        self._shutdown()

    def _shutdown(self):
        with self._send_lock:
            if self._closed:
                return
            self._closed = True
        try:
            self._sock.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass
        self._sock.close()
