"""deploy/ as it is used: Debian's real nginx with a self-signed certificate, configured from
deploy/nginx/frameless.conf.template, in front of `frameless serve` on loopback, streaming over
wss:// to the Python viewer and to the browser client; the systemd unit verified; the container's
runtime packages checked against what the binary links. (No container runtime runs here: the
Dockerfile's package selections are checked, not built.)"""
import json
import os
import pathlib
import re
import shutil
import subprocess

import pytest

from conftest import BUILD, ROOT
from service_fixtures import LiveServer
from nginx_proxy import DEPLOY, nginx_in_front, self_signed

VIEW = ROOT / ".venv" / "bin" / "frameless-view"
TOKEN = "deploy-token-0123456789"


@pytest.fixture
def tls_proxy(tmp_path):
    """frameless serve on loopback behind nginx with TLS; yields (https URL, certificate, server)."""
    cert, key = self_signed(tmp_path)
    server = LiveServer("--token", TOKEN, width=96, height=64)
    try:
        with nginx_in_front(tmp_path, cert, key, [server.port]) as proxy:
            yield proxy.url, cert, server
    finally:
        server.stop()


def test_01_the_python_viewer_streams_over_wss_through_nginx(tls_proxy, tmp_path):
    url, cert, _ = tls_proxy
    shot = tmp_path / "shot.png"
    env = dict(os.environ, SSL_CERT_FILE=str(cert))
    r = subprocess.run([str(VIEW), url.replace("https://", "wss://") + "/ws", "--token", TOKEN, "--headless",
                        "--screenshot", str(shot), "--seconds", "3"], capture_output=True, text=True, timeout=90, env=env)
    assert r.returncode == 0, r.stderr
    from PIL import Image
    import numpy as np
    image = np.asarray(Image.open(shot).convert("RGB"))
    assert image.shape == (64, 96, 3) and image.std() > 5, "a picture came through"


def test_02_the_browser_client_streams_over_https_through_nginx(tls_proxy):
    url, _, _ = tls_proxy
    if not shutil.which("chromium"):
        pytest.fail("chromium missing: run deploy/install-deps.sh")
    r = subprocess.run(["node", str(ROOT / "tests" / "browser" / "stream_once.mjs"), f"{url}/?token={TOKEN}",
                        "--ignore-https-errors"], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    result = json.loads(r.stdout.strip().splitlines()[-1])
    assert result["streaming"] and not result["problems"], result


def test_03_the_proxy_keeps_the_origin_check(tls_proxy):
    url, cert, _ = tls_proxy
    import asyncio
    import ssl
    from websockets.asyncio.client import connect
    from websockets.exceptions import InvalidStatus
    context = ssl.create_default_context(cafile=str(cert))

    async def go():
        with pytest.raises(InvalidStatus) as e:
            await connect(url.replace("https://", "wss://") + "/ws", ssl=context, origin="https://evil.example")
        return e.value.response.status_code
    assert asyncio.run(asyncio.wait_for(go(), 60)) == 403


def test_04_the_systemd_unit_verifies(tmp_path):
    if not shutil.which("systemd-analyze"):
        pytest.skip("systemd-analyze is not on this machine")
    unit = (DEPLOY / "systemd" / "frameless.service").read_text()
    local = tmp_path / "frameless.service"
    local.write_text(unit.replace("/usr/local/bin/frameless", str(BUILD / "bin" / "frameless")))
    r = subprocess.run(["systemd-analyze", "verify", str(local)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and "frameless.service" not in r.stderr, r.stderr
    broken = tmp_path / "broken.service"
    broken.write_text(local.read_text().replace("ExecStart=", "ExecStart=/nonexistent/frameless-missing #"))
    r = subprocess.run(["systemd-analyze", "verify", str(broken)], capture_output=True, text=True, timeout=60)
    assert r.returncode != 0 or "broken.service" in r.stderr, "the check can fail"
    for option in ("DynamicUser=yes", "NoNewPrivileges=yes", "ProtectSystem=strict", "SystemCallFilter=@system-service",
                   "--bind 127.0.0.1", "MemoryMax="):
        assert option in unit, option


def pinned(path):
    out = {}
    for line in path.read_text().splitlines():
        line = line.split("#")[0].strip()
        if line:
            name, version = line.split("=", 1)
            out[name] = version
    return out


def test_05_the_container_runtime_packages_cover_the_binary():
    """The binary's libraries and its image codec module's (opened on first use, beside it or in
    ../lib/frameless/) all come from packages the runtime stage installs."""
    runtime = pinned(DEPLOY / "runtime-packages.txt")
    for binary in (BUILD / "bin" / "frameless", BUILD / "bin" / "libframeless_image_codec.so"):
        needed = re.findall(r"NEEDED\s+(\S+)", subprocess.run(["objdump", "-p", str(binary)],
                                                             capture_output=True, text=True, check=True).stdout)
        assert needed, binary
        paths = dict(re.findall(r"^\s*(\S+) => (\S+)", subprocess.run(["ldd", str(binary)],
                                                                       capture_output=True, text=True).stdout, re.M))
        for soname in needed:
            path = pathlib.Path(paths[soname])
            candidates = [str(path), str(path.resolve()),
                          "/usr" + str(path) if not str(path).startswith("/usr") else str(path)[4:]]
            owners = {line.split(":")[0] for c in candidates
                      for line in subprocess.run(["dpkg", "-S", c], capture_output=True, text=True).stdout.splitlines()}
            assert owners & set(runtime), \
                f"{binary.name}: {soname} ({path}) comes from {owners}, which deploy/runtime-packages.txt lacks"


def test_06_the_dockerfile_builds_from_the_pinned_lists_and_runs_unprivileged():
    text = (DEPLOY / "Dockerfile").read_text()
    stages = re.findall(r"^FROM (\S+)", text, re.M)
    assert stages == ["debian:12", "debian:12-slim"], stages
    assert re.search(r"^USER 10001", text, re.M) and "HEALTHCHECK" in text and "/healthz" in text
    # The build stage's selection, run on the real list: every build tool and -dev package, none
    # of the test machinery.
    select = re.search(r"grep -E '([^']+)'", text).group(1)
    chosen = {n for n in pinned(DEPLOY / "debian-packages.txt") if re.match(select, f"{n}=")}
    chosen = {n for n in chosen if not n.startswith("libclang")}
    for name in ("cmake", "ninja-build", "g++", "libembree-dev", "libopenimageio-dev", "libboost-dev", "libgtest-dev"):
        assert name in chosen, name
    assert not chosen & {"chromium", "xvfb", "nginx", "clang", "python3"}, chosen
    assert "runtime-packages.txt" in text
    # The image codec module goes where the binary in /usr/local/bin looks for it.
    assert re.search(r"^COPY --from=build /src/build/bin/libframeless_image_codec.so "
                     r"/usr/local/lib/frameless/libframeless_image_codec.so$", text, re.M), "the codec module"
