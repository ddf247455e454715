"""Free UDP ports for tests that open python-can's udp_multicast buses."""
from __future__ import annotations

import socket


def free_udp_base_port(n: int = 3) -> int:
    """A port P with P .. P + n - 1 free for UDP (udp_multicast's bus i uses P + i)."""
    for _ in range(50):
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.bind(("", 0))
            base = s.getsockname()[1]
        if base + n - 1 > 65535:
            continue
        socks = []
        try:
            for port in range(base, base + n):
                sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                socks.append(sock)
                sock.bind(("", port))
            return base
        except OSError:
            continue
        finally:
            for sock in socks:
                sock.close()
    raise AssertionError("no three consecutive free UDP ports")
