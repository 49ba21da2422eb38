#!/usr/bin/python3
"""A TCP proxy that breaks the first connection once, to test that agents
resume with the same (tick, seq).

    flaky_proxy.py TARGET_HOST:PORT CUT_AFTER_BYTES

Listens on 127.0.0.1:0 and prints "listening on 127.0.0.1:PORT" first.
Forwards every connection to TARGET. The first connection is reset (both
sides, SO_LINGER 0) once CUT_AFTER_BYTES bytes have gone from the server to
the client, and "cut" is printed; later connections are left alone. Runs
until killed.
"""

import selectors
import socket
import struct
import sys
import threading

_cut_done = threading.Event()


def _reset(sock):
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
        sock.close()
    except OSError:
        pass


def _forward(client, server, budget):
    """Copies both ways in one thread (so that no other thread is blocked
    in recv() on a socket this one closes: the reset must go out at once).
    With a budget, resets both sockets once that many bytes have gone from
    the server to the client."""
    peer = {client: server, server: client}
    sent = 0
    with selectors.DefaultSelector() as selector:
        selector.register(client, selectors.EVENT_READ)
        selector.register(server, selectors.EVENT_READ)
        try:
            while True:
                for key, _ in selector.select():
                    source = key.fileobj
                    data = source.recv(65536)
                    if not data:
                        raise EOFError
                    if source is server and budget is not None:
                        if sent + len(data) >= budget:
                            client.sendall(data[:budget - sent])
                            _cut_done.set()
                            print("cut", flush=True)
                            _reset(client)
                            _reset(server)
                            return
                        sent += len(data)
                    peer[source].sendall(data)
        except (OSError, EOFError):
            pass
    client.close()
    server.close()


def main():
    host, port = sys.argv[1].rsplit(":", 1)
    cut_after = int(sys.argv[2])
    listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    listener.bind(("127.0.0.1", 0))
    listener.listen(16)
    print(f"listening on 127.0.0.1:{listener.getsockname()[1]}", flush=True)
    first = True
    while True:
        client, _ = listener.accept()
        server = socket.create_connection((host, int(port)))
        for s in (client, server):  # gRPC's small frames must not wait for Nagle
            s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        budget = cut_after if first else None
        first = False
        threading.Thread(target=_forward, args=(client, server, budget), daemon=True).start()


if __name__ == "__main__":
    main()
