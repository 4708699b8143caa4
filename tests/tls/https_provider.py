#!/usr/bin/env python3
"""An HTTPS server on 127.0.0.1 shaped like an OpenAI-compatible VLM API, on
Python's own TLS (OpenSSL), for convoi-daemon/tests/vlm_https.rs.

    https_provider.py CERT KEY BODY_FILE COUNT

Prints `port N` once listening, answers COUNT POST requests (or gives up
after 30 s) with status 200 and the bytes of BODY_FILE, and prints one line
`request PATH` per request it read. A handshake the client aborts (a
certificate it refused) prints `tls error ...` and counts as served.
"""
import http.server
import socket
import ssl
import sys
import time


def main():
    cert, key, body_file, count = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
    body = open(body_file, "rb").read()

    class Handler(http.server.BaseHTTPRequestHandler):
        protocol_version = "HTTP/1.1"

        def do_POST(self):
            length = int(self.headers.get("Content-Length", "0"))
            self.rfile.read(length)
            print(f"request {self.path}", flush=True)
            self.send_response(200)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(body)))
            self.send_header("Connection", "close")
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, *args):
            pass

    ctx = ssl.SSLContext(ssl.PROTOCOL_TLS_SERVER)
    ctx.load_cert_chain(cert, key)
    server = http.server.HTTPServer(("127.0.0.1", 0), Handler)
    server.socket.settimeout(1.0)
    print(f"port {server.server_address[1]}", flush=True)
    deadline = time.monotonic() + 30
    served = 0
    while served < count and time.monotonic() < deadline:
        try:
            sock, addr = server.socket.accept()
        except socket.timeout:
            continue
        served += 1
        sock.settimeout(10)
        try:
            tls = ctx.wrap_socket(sock, server_side=True)
        except (ssl.SSLError, OSError) as e:
            print(f"tls error {e}", flush=True)
            sock.close()
            continue
        try:
            Handler(tls, addr, server)
        finally:
            tls.close()


if __name__ == "__main__":
    main()
