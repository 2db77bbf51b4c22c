"""A stand-in for an OpenAI-compatible chat-completions server (and a RAM tagger): a
standard-library HTTP server on a loopback port, a thread per connection, answering every query
validly after an optional delay and counting what it saw. Used by the Ray tests and the
scheduling benchmark (python/benchmarks/ray_scheduling.py)."""

import json
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

#: The answer to each structured query, by its JSON schema's name (the navigate query otherwise).
ANSWERS = {
    "arrow_choice": {"rationale": "open floor", "action": 1},
    "target_verification": {"rationale": "unsure", "verified": False},
    "corrected_direction": {"rationale": "new area", "direction": 90},
}
NAVIGATE = {"description": "a hall with a door", "rationale": "the door",
            "target_visible": False, "direction": 30}


class _Server(ThreadingHTTPServer):
    # The listen backlog is set when the socket binds: a small one drops the connections of a
    # burst of clients, which then wait for TCP to try again (a second or more).
    request_queue_size = 1024
    daemon_threads = True


class StandIn:
    """``with StandIn(delay_s=2.0) as server:`` … ``server.url``, ``server.chat``."""

    def __init__(self, delay_s: float = 0.0) -> None:
        self.delay_s = delay_s
        self.chat = 0
        self.tag = 0
        self.in_flight = 0
        self.max_in_flight = 0
        self._lock = threading.Lock()
        stand_in = self

        class Handler(BaseHTTPRequestHandler):
            protocol_version = "HTTP/1.1"

            def log_message(self, *args):  # quiet
                pass

            def do_POST(self):
                length = int(self.headers.get("content-length") or 0)
                body = json.loads(self.rfile.read(length) or b"null")
                with stand_in._lock:
                    stand_in.in_flight += 1
                    stand_in.max_in_flight = max(stand_in.max_in_flight, stand_in.in_flight)
                try:
                    if stand_in.delay_s:
                        time.sleep(stand_in.delay_s)
                    if self.path.endswith("/chat/completions"):
                        with stand_in._lock:
                            stand_in.chat += 1
                        name = ((body or {}).get("response_format") or {}).get(
                            "json_schema", {}).get("name")
                        content = ANSWERS.get(name, NAVIGATE)
                        reply = {
                            "id": "chatcmpl-1", "object": "chat.completion", "created": 1,
                            "model": "stand-in",
                            "choices": [{"index": 0, "finish_reason": "stop", "logprobs": None,
                                         "message": {"role": "assistant",
                                                     "content": json.dumps(content),
                                                     "refusal": None}}],
                            "usage": {"prompt_tokens": 700, "completion_tokens": 30,
                                      "total_tokens": 730},
                        }
                    elif self.path.endswith("/tag"):
                        with stand_in._lock:
                            stand_in.tag += 1
                        reply = {"tags": ["couch", "lamp", "door"], "scores": {"couch": 0.9}}
                    else:
                        reply = {"error": {"message": "not found"}}
                finally:
                    with stand_in._lock:
                        stand_in.in_flight -= 1
                data = json.dumps(reply).encode()
                self.send_response(200)
                self.send_header("content-type", "application/json")
                self.send_header("content-length", str(len(data)))
                self.end_headers()
                self.wfile.write(data)

        self._server = _Server(("0.0.0.0", 0), Handler)
        host, port = "127.0.0.1", self._server.server_address[1]
        self.url = f"http://{host}:{port}/v1"
        self.ram_url = f"http://{host}:{port}"
        self._thread = threading.Thread(target=self._server.serve_forever, daemon=True)

    def __enter__(self) -> "StandIn":
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._server.shutdown()
        self._server.server_close()
