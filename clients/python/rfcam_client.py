# SPDX-License-Identifier: MIT
"""rfcamd stream protocol client (docs/protocol.md), standard library only; numpy optional."""
import json
import socket
import struct
import time

MAGIC = 0x31434652
VERSION = 1
HELLO, GET_INFO, GET_FRAME, SUBSCRIBE, UNSUBSCRIBE, GET_STATUS, PING, GET_POSES = range(1, 9)
HELLO_REPLY, INFO, EDGE_FRAME, OK, STATUS, PONG, POSES, ERROR = (
    0x8001, 0x8002, 0x8003, 0x8005, 0x8006, 0x8007, 0x8008, 0x80FF)
# ERROR codes (docs/protocol.md); the connection stays open after UNKNOWN_TYPE, BAD_PAYLOAD, NOT_READY, DISABLED.
(E_BAD_MAGIC, E_BAD_VERSION, E_TOO_LARGE, E_UNKNOWN_TYPE, E_BAD_PAYLOAD, E_UNAUTHORIZED, E_BUSY, E_NOT_READY,
 E_TIMEOUT, E_DISABLED) = range(1, 11)
RAW, RLE, PNG = 0, 1, 2
WITH_CONFIDENCE, WITH_M1 = 1, 2
_META = struct.Struct("<QQQIIQQBBHHHIQQII")  # 84 bytes


class ProtocolError(Exception):
    pass


class ServerError(ProtocolError):
    """An ERROR reply: `code` (E_NOT_READY, E_DISABLED, ...) and the server's message."""

    def __init__(self, code, message):
        super().__init__("error %d: %s" % (code, message))
        self.code = code
        self.message = message


def rle_decode(data, expected):
    out = bytearray()
    i = 0
    while i < len(data):
        value = data[i]
        i += 1
        run = shift = 0
        while True:
            if i >= len(data):
                raise ProtocolError("rle: truncated run")
            b = data[i]
            i += 1
            run |= (b & 0x7F) << shift
            shift += 7
            if not b & 0x80:
                break
        if run == 0 or len(out) + run > expected:
            raise ProtocolError("rle: run exceeds the frame")
        out += bytes([value]) * run
    if len(out) != expected:
        raise ProtocolError("rle: %d pixels, expected %d" % (len(out), expected))
    return bytes(out)


class EdgeFrame:
    """One edge frame: metadata (dict), labels (bytes, or numpy array), optional confidence and m1."""

    def __init__(self, payload):
        (meta_bytes,) = struct.unpack_from("<I", payload, 0)
        fields = _META.unpack_from(payload, 4)
        names = ("frame_id m1_sequence m2_sequence m1_mcu_counter m2_mcu_counter m1_timestamp_ns "
                 "m2_timestamp_ns newest n_leds reserved width height extraction_us published_ns "
                 "dropped_frames skipped section_count").split()
        self.meta = dict(zip(names, fields))
        self.width, self.height = self.meta["width"], self.meta["height"]
        self.labels = self.confidence = self.m1 = None
        self.m1_png = None
        off = 4 + meta_bytes
        for _ in range(self.meta["section_count"]):
            kind, enc, _r, length = struct.unpack_from("<BBHI", payload, off)
            off += 8
            data = bytes(payload[off:off + length])
            off += length
            if kind == 1:
                self.labels_encoding = enc
                if enc == RAW:
                    self.labels = data
                elif enc == RLE:
                    self.labels = rle_decode(data, self.width * self.height)
                else:
                    self.labels_png = data  # decode with any PNG library
            elif kind == 2:
                self.confidence = data
            elif kind == 3:
                if enc == PNG:
                    self.m1_png = data
                else:
                    self.m1 = data

    def labels_array(self):
        import numpy as np  # optional
        return np.frombuffer(self.labels, dtype=np.uint8).reshape(self.height, self.width)


class Client:
    def __init__(self, host="127.0.0.1", port=7878, token=None, timeout=10.0):
        self.sock = socket.create_connection((host, port), timeout=timeout)
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.next_id = 1
        if token:
            t = token.encode()
            self._request(HELLO, struct.pack("<HH", VERSION, len(t)) + t)

    def close(self):
        self.sock.close()

    def send(self, msg_type, payload=b""):
        rid = self.next_id
        self.next_id += 1
        self.sock.sendall(struct.pack("<IHHII", MAGIC, VERSION, msg_type, rid, len(payload)) + payload)
        return rid

    def _exact(self, n):
        buf = bytearray()
        while len(buf) < n:
            chunk = self.sock.recv(min(n - len(buf), 1 << 20))
            if not chunk:
                raise ProtocolError("connection closed by the server")
            buf += chunk
        return bytes(buf)

    def read(self):
        magic, version, msg_type, rid, n = struct.unpack("<IHHII", self._exact(16))
        if magic != MAGIC:
            raise ProtocolError("bad magic")
        payload = self._exact(n)
        if msg_type == ERROR:
            code, _ = struct.unpack_from("<HH", payload)
            raise ServerError(code, payload[4:].decode(errors="replace"))
        return msg_type, rid, payload

    def _request(self, msg_type, payload=b""):
        rid = self.send(msg_type, payload)
        while True:
            t, r, p = self.read()
            if r == rid:
                return t, p

    def info(self):
        return json.loads(self._request(GET_INFO)[1])

    def status(self):
        return json.loads(self._request(GET_STATUS)[1])

    def get_poses(self, wait=0.0):
        """The newest bin-picking result (POSES, docs/picking.md) as a dict: frame_id, timestamp_ns,
        compute_ms, models, detections [{model, score, x_mm, y_mm, z_mm, roll_deg, pitch_deg,
        yaw_deg, u_px, v_px, ...}], ... Before the first result the server answers not_ready:
        with `wait` > 0 this retries for up to that many seconds, else it raises ServerError
        (code E_NOT_READY). Picking off in rfcamd.toml: ServerError with code E_DISABLED."""
        deadline = time.monotonic() + wait
        while True:
            try:
                return json.loads(self._request(GET_POSES)[1])
            except ServerError as e:
                if e.code != E_NOT_READY or time.monotonic() >= deadline:
                    raise
            time.sleep(0.2)

    def get_frame(self, encoding=RLE, flags=0, m1_encoding=RAW):
        return EdgeFrame(self._request(GET_FRAME, bytes([encoding, flags, m1_encoding, 0]))[1])

    def frames(self, count, encoding=RLE, flags=0, m1_encoding=RAW):
        """Subscribes and yields `count` edge frames (newest first when the client is slow)."""
        sub = self.send(SUBSCRIBE, bytes([encoding, flags, m1_encoding, 0]))
        got = 0
        while got < count:
            t, r, p = self.read()
            if t == EDGE_FRAME and r == sub:
                got += 1
                yield EdgeFrame(p)
        self.send(UNSUBSCRIBE)
