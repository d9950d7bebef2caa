"""Makes the README's screenshots (docs/*.png): the page on `frameless serve scenes/` (its first
view, the help overlay, a narrow window, and after the server went away) and `frameless-view`
under Xvfb. Run from the repository root after `make build`:  .venv/bin/python docs/make_screenshots.py"""
import pathlib
import re
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"


def main() -> int:
    server = subprocess.Popen([str(ROOT / "build" / "bin" / "frameless"), "serve", str(ROOT / "scenes"), "--port", "0",
                               "--width", "400", "--height", "250", "--threads", "2"],
                              stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        port = re.search(r"http://127\.0\.0\.1:(\d+)/", server.stdout.readline()).group(1)
        subprocess.run(["xvfb-run", "-a", "-s", "-screen 0 1280x800x24", str(ROOT / ".venv" / "bin" / "frameless-view"),
                        f"ws://127.0.0.1:{port}/ws", "--size", "640x400", "--screenshot",
                        str(DOCS / "frameless-view.png"), "--seconds", "6"], check=True, timeout=120)
        subprocess.run(["node", str(DOCS / "screenshots.mjs"), f"http://127.0.0.1:{port}/?scale=server", str(server.pid),
                        str(DOCS)], check=True, timeout=180, cwd=ROOT)
    finally:
        if server.poll() is None:
            server.terminate()
        server.wait(timeout=15)
    for png in sorted(DOCS.glob("*.png")):
        print(f"{png.relative_to(ROOT)}: {png.stat().st_size // 1024} KiB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
