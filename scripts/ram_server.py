#!/usr/bin/env python3
"""Reference RAM tagging server for rememnav's `RamTagger` (contract in docs/backends.md).

    POST /tag   {"image": "<data URL or bare base64>", "threshold": <optional float>}
            ->  {"tags": ["armchair", ...], "scores": {"armchair": 0.91, ...}}
    GET /health -> {"status": "ok", "model": "..."}

Wraps the `recognize-anything` package (https://github.com/xinyu1205/recognize-anything).
Needs: pip install git+https://github.com/xinyu1205/recognize-anything.git torch pillow
and a checkpoint (ram_plus_swin_large_14m.pth or ram_swin_large_14m.pth from the HF hub).

    python scripts/ram_server.py --checkpoint ram_plus_swin_large_14m.pth --port 8001

Standard library HTTP server (one request at a time on the GPU, threads for I/O); not used by
any test and not run here (no GPU, no weights). Without `threshold` RAM's per-class thresholds
apply; with it, one threshold for every class.
"""

import argparse
import base64
import io
import json
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer


def load_model(checkpoint, variant, image_size, device):
    import torch
    from ram import get_transform
    from ram.models import ram, ram_plus

    build = ram_plus if variant == "ram_plus" else ram
    model = build(pretrained=checkpoint, image_size=image_size, vit="swin_l")
    model.eval().to(device)
    return model, get_transform(image_size=image_size), torch


class Tagger:
    def __init__(self, args):
        self.device = args.device
        self.model, self.transform, self.torch = load_model(
            args.checkpoint, args.variant, args.image_size, args.device
        )
        self.lock = threading.Lock()
        self.name = args.variant

    def tag(self, image, threshold):
        """RAM's own `generate_tag` (tags in tag-list order, " | "-joined); a request
        threshold replaces the per-class thresholds for this call. Scores are not returned
        (RAM does not expose them; they are optional in the contract)."""
        torch = self.torch
        x = self.transform(image).unsqueeze(0).to(self.device)
        with self.lock, torch.no_grad():
            saved = self.model.class_threshold
            if threshold is not None:
                self.model.class_threshold = torch.full_like(saved, float(threshold))
            try:
                tags_en, _ = self.model.generate_tag(x)
            finally:
                self.model.class_threshold = saved
        return [t.strip() for t in tags_en[0].split("|") if t.strip()]


def decode_image(data):
    from PIL import Image

    if data.startswith("data:"):
        data = data.split(",", 1)[1]
    return Image.open(io.BytesIO(base64.b64decode(data))).convert("RGB")


def make_handler(tagger):
    class Handler(BaseHTTPRequestHandler):
        def _send(self, status, body):
            payload = json.dumps(body).encode()
            self.send_response(status)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(payload)))
            self.end_headers()
            self.wfile.write(payload)

        def do_GET(self):
            if self.path == "/health":
                self._send(200, {"status": "ok", "model": tagger.name})
            else:
                self._send(404, {"detail": "not found"})

        def do_POST(self):
            if self.path != "/tag":
                return self._send(404, {"detail": "not found"})
            try:
                length = int(self.headers.get("Content-Length", "0"))
                request = json.loads(self.rfile.read(length))
                image = decode_image(request["image"])
                threshold = request.get("threshold")
            except Exception as e:  # noqa: BLE001 - any bad input is the client's error
                return self._send(400, {"detail": f"bad request: {e}"})
            try:
                tags = tagger.tag(image, threshold)
            except Exception as e:  # noqa: BLE001
                return self._send(500, {"detail": f"tagging failed: {e}"})
            self._send(200, {"tags": tags})

        def log_message(self, fmt, *args):
            pass

    return Handler


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--checkpoint", required=True)
    p.add_argument("--variant", choices=["ram", "ram_plus"], default="ram_plus")
    p.add_argument("--image-size", type=int, default=384)
    p.add_argument("--device", default="cuda")
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=int, default=8001)
    args = p.parse_args()
    server = ThreadingHTTPServer((args.host, args.port), make_handler(Tagger(args)))
    print(f"RAM server on http://{args.host}:{args.port}", flush=True)
    server.serve_forever()


if __name__ == "__main__":
    main()
