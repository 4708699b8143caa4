"""A VLM stand-in for the measurement scripts (not a VLM): an OpenAI-compatible
chat-completions server on 127.0.0.1 that answers every request with marker 1.

    python3 scripts/vlm-stand-in.py PORT_FILE SECONDS

writes the port it listens on to PORT_FILE and stops after SECONDS.
"""

import http.server
import json
import sys
import threading

BODY = json.dumps(
    {"choices": [{"index": 0, "message": {"role": "assistant", "content": "[1]"}, "finish_reason": "stop"}]}
).encode()


class Handler(http.server.BaseHTTPRequestHandler):
    def do_POST(self):
        self.rfile.read(int(self.headers.get("content-length", 0)))
        self.send_response(200)
        self.send_header("content-type", "application/json")
        self.send_header("content-length", str(len(BODY)))
        self.end_headers()
        self.wfile.write(BODY)

    def log_message(self, *args):
        pass


def main():
    port_file, seconds = sys.argv[1], float(sys.argv[2])
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    with open(port_file, "w") as f:
        f.write(str(server.server_address[1]))
    threading.Timer(seconds, server.shutdown).start()
    server.serve_forever()


if __name__ == "__main__":
    main()
