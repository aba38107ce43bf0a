"""A socketcand server on loopback TCP, speaking what python-can's ``socketcand`` interface speaks.

The protocol (linux-can/socketcand, raw mode): the server greets ``< hi >``; the
client opens a bus ``< open vcan0 >`` and switches to ``< rawmode >``, each
answered ``< ok >``; then the server pushes ``< frame ID SEC.USEC DATA >``
(ID hex, three digits for 11-bit ids, DATA hex without spaces) and the client
sends ``< send ID LEN B0 B1 ... >``.  Frames one client sends reach the
simulated controllers and every other client, as on a real bus.

A client that stops reading (a deadlocked CAN service) must not stall the
simulator: each client has a bounded outbox served by its own thread, and
frames that do not fit are dropped.  A client that sends more than
:data:`MAX_MESSAGE` bytes without ending a message (``>``) is disconnected: no
message of the protocol is that long, so its input buffer stays bounded.

Who may connect: python-can's ``socketcand`` interface speaks TCP only (host and
port; no Unix socket, no credentials), so the server listens on loopback alone and
checks each connection's peer: the kernel's table of TCP sockets
(``/proc/net/tcp``) names the user owning the client's end, and a connection from
another user than the simulator's is closed before the greeting (:func:`peer_uid`).
A real socketcand deployment is firewalled the same way.
"""

from __future__ import annotations

import os
import queue
import socket
import sys
import threading
import time
from typing import Callable

from mbd.robot.sim.controllers import Frame

__all__ = ["SocketcandServer", "format_frame", "parse_send"]

HANDSHAKE_SETTLE = 0.2  # seconds between the last ``< ok >`` and the first frame
#: The longest message a client may send (``< send 7FF 8 FF FF FF FF FF FF FF FF >`` is 40).
MAX_MESSAGE = 256


def peer_uid(conn: socket.socket) -> int | None:
    """The user owning the other end of a loopback TCP connection (``/proc/net/tcp``), None if unknown."""
    peer_host, peer_port = conn.getpeername()[:2]
    local_host, local_port = conn.getsockname()[:2]

    def hexed(host: str, port: int) -> str:  # as the kernel prints it: the address in host byte order
        return f"{int.from_bytes(socket.inet_aton(host), sys.byteorder):08X}:{port:04X}"

    wanted = (hexed(peer_host, peer_port), hexed(local_host, local_port))
    try:
        with open("/proc/net/tcp", encoding="ascii") as table:
            next(table)
            for line in table:
                fields = line.split()
                if (fields[1], fields[2]) == wanted:
                    return int(fields[7])
    except (OSError, ValueError, IndexError, StopIteration):
        return None
    return None


def format_frame(frame: Frame, at: float) -> str:
    """``< frame ID SEC.USEC DATA >`` for one frame."""
    can_id, data = frame
    ident = f"{can_id:03X}" if can_id <= 0x7FF else f"{can_id:08X}"
    return f"< frame {ident} {at:.6f} {data.hex().upper()} >"


def parse_send(text: str) -> Frame | None:
    """The frame of a ``< send ID LEN B0 ... >`` command, None if it is not one."""
    parts = text.strip("<> ").split()
    if len(parts) < 3 or parts[0] != "send":
        return None
    try:
        can_id = int(parts[1], 16)
        length = int(parts[2], 16)
        data = bytes(int(b, 16) for b in parts[3 : 3 + length])
    except ValueError:
        return None
    return can_id, data


class _Client:
    def __init__(self, conn: socket.socket) -> None:
        self.conn = conn
        self.outbox: queue.Queue[str | None] = queue.Queue(maxsize=2000)
        self.raw = False
        self.closed = False

    def push(self, text: str) -> None:
        try:
            self.outbox.put_nowait(text)
        except queue.Full:
            pass  # a client that does not read loses frames, like a full socket buffer

    def writer(self) -> None:
        while not self.closed:
            text = self.outbox.get()
            if text is None:
                return
            try:
                self.conn.sendall(text.encode("ascii"))
            except OSError:
                self.closed = True
                return


class SocketcandServer:
    """Serves one CAN bus (``channel``) to any number of socketcand clients on ``host`` (loopback)."""

    def __init__(self, port: int, channel: str, on_frame: Callable[[Frame], None], host: str = "127.0.0.1") -> None:
        self.channel = channel
        self.on_frame = on_frame
        self._listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self._listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self._listener.bind((host, port))
        self._listener.listen(8)
        self.port = self._listener.getsockname()[1]
        self._clients: list[_Client] = []
        #: Connections closed unserved: from another user, or past :data:`MAX_MESSAGE` unended.
        self.refused = 0
        self._lock = threading.Lock()
        self._stopped = threading.Event()
        self._accept_thread = threading.Thread(target=self._accept, name="socketcand-accept", daemon=True)

    def start(self) -> None:
        self._accept_thread.start()

    def broadcast(self, frames: list[Frame], exclude: _Client | None = None) -> None:
        """Push frames from the bus to every client in raw mode."""
        if not frames:
            return
        at = time.time()
        text = "".join(format_frame(f, at) for f in frames)
        with self._lock:
            clients = [c for c in self._clients if c.raw and not c.closed and c is not exclude]
        for client in clients:
            client.push(text)

    def close(self) -> None:
        self._stopped.set()
        try:
            self._listener.close()
        except OSError:
            pass
        with self._lock:
            clients = list(self._clients)
        for client in clients:
            client.closed = True
            client.outbox.put(None)
            try:
                client.conn.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
            client.conn.close()

    # -- per connection ----------------------------------------------------
    def _accept(self) -> None:
        while not self._stopped.is_set():
            try:
                conn, _ = self._listener.accept()
            except OSError:
                return
            try:
                uid = peer_uid(conn)
            except OSError:
                uid = None
            if uid != os.getuid():  # another user of this machine (or one we cannot tell): not on our bus
                self.refused += 1
                conn.close()
                continue
            conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            client = _Client(conn)
            threading.Thread(target=self._serve, args=(client,), name="socketcand-client", daemon=True).start()

    def _serve(self, client: _Client) -> None:
        conn = client.conn
        buffer = ""
        try:
            conn.sendall(b"< hi >")
            while not self._stopped.is_set():
                chunk = conn.recv(4096)
                if not chunk:
                    break
                buffer += chunk.decode("ascii", errors="replace")
                while True:
                    start = buffer.find("<")
                    end = buffer.find(">", start + 1)
                    if start < 0 or end < 0:
                        break
                    message = buffer[start : end + 1]
                    buffer = buffer[end + 1 :]
                    self._handle(client, message)
                if len(buffer) > MAX_MESSAGE:  # no message is that long: a flood, not a client
                    self.refused += 1
                    break
        except OSError:
            pass
        finally:
            client.closed = True
            client.outbox.put(None)
            with self._lock:
                if client in self._clients:
                    self._clients.remove(client)
            try:
                conn.close()
            except OSError:
                pass

    def _handle(self, client: _Client, message: str) -> None:
        words = message.strip("<> ").split()
        if not words:
            return
        command = words[0]
        if command == "open":
            if len(words) > 1 and words[1] == self.channel:
                client.conn.sendall(b"< ok >")
            else:
                client.conn.sendall(b"< error could not open bus >")
        elif command == "rawmode":
            client.conn.sendall(b"< ok >")
            threading.Thread(target=self._go_raw, args=(client,), daemon=True).start()
        elif command == "send":
            frame = parse_send(message)
            if frame is not None:
                self.on_frame(frame)
                self.broadcast([frame], exclude=client)
        elif command == "echo":
            client.conn.sendall(b"< echo >")

    def _go_raw(self, client: _Client) -> None:
        # python-can reads each handshake answer with one recv: let the last ``< ok >``
        # arrive alone before frames follow it.
        time.sleep(HANDSHAKE_SETTLE)
        threading.Thread(target=client.writer, name="socketcand-writer", daemon=True).start()
        with self._lock:
            client.raw = True
            self._clients.append(client)
