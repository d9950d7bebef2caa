"""Debian's real nginx on loopback, configured from deploy/nginx/frameless.conf.template as the nginx
image would fill it in, in front of one or more `frameless serve` backends; for tests/deploy."""
import contextlib
import pathlib
import re
import shutil
import signal
import socket
import subprocess
import time

from conftest import ROOT

DEPLOY = ROOT / "deploy"


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def render_template(text, values):
    out = re.sub(r"\$\{(FRAMELESS_[A-Z_]+)\}", lambda m: values[m.group(1)], text)
    assert "${" not in out, out
    return out


def require(tool):
    if not shutil.which(tool) and not pathlib.Path(f"/usr/sbin/{tool}").exists():
        raise AssertionError(f"{tool} missing: run deploy/install-deps.sh")


def self_signed(folder):
    """A certificate for 127.0.0.1 and its key, valid for a day."""
    require("openssl")
    cert, key = folder / "cert.pem", folder / "key.pem"
    subprocess.run(["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "1", "-subj", "/CN=127.0.0.1",
                    "-addext", "subjectAltName=IP:127.0.0.1", "-keyout", str(key), "-out", str(cert)],
                   check=True, capture_output=True)
    return cert, key


@contextlib.contextmanager
def nginx_in_front(folder, cert, key, backend_ports, fail_timeout="10s", per_address=32):
    """nginx from the template with one `server` line per backend port; yields a Proxy."""
    require("nginx")
    port = free_port()
    backends = folder / "backends.conf"

    def write_backends(ports):
        backends.write_text("".join(f"server 127.0.0.1:{p} max_fails=1 fail_timeout={fail_timeout};\n" for p in ports))
    write_backends(backend_ports)
    site = render_template((DEPLOY / "nginx" / "frameless.conf.template").read_text(), {
        "FRAMELESS_LISTEN": f"127.0.0.1:{port}", "FRAMELESS_BACKENDS": str(backends),
        "FRAMELESS_CERT": str(cert), "FRAMELESS_KEY": str(key),
        "FRAMELESS_CONNECTIONS_PER_ADDRESS": str(per_address)})
    (folder / "logs").mkdir(exist_ok=True)
    # The wrapper a distribution's nginx.conf would be; as root the workers stay root so they can
    # read the pytest folder (a real install runs them as www-data on /etc/nginx files).
    (folder / "nginx.conf").write_text(f"""
user root;
worker_processes 1;
pid {folder}/nginx.pid;
error_log stderr warn;
events {{ worker_connections 256; }}
http {{
    access_log off;
    client_body_temp_path {folder}/body;
    proxy_temp_path {folder}/proxy;
    fastcgi_temp_path {folder}/fastcgi;
    uwsgi_temp_path {folder}/uwsgi;
    scgi_temp_path {folder}/scgi;
{site}
}}
""")
    nginx = subprocess.Popen([shutil.which("nginx") or "/usr/sbin/nginx", "-p", str(folder), "-c",
                              str(folder / "nginx.conf"), "-g", "daemon off;"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 30
    while True:
        if nginx.poll() is not None:
            raise AssertionError(f"nginx exited: {nginx.stderr.read()}")
        try:
            socket.create_connection(("127.0.0.1", port), timeout=1).close()
            break
        except OSError:
            if time.monotonic() > deadline:
                nginx.kill()
                raise AssertionError("nginx did not listen")
            time.sleep(0.05)
    try:
        yield Proxy(f"https://127.0.0.1:{port}", nginx, write_backends)
    finally:
        nginx.terminate()
        nginx.wait(timeout=30)


def workers(master):
    return set(subprocess.run(["pgrep", "-P", str(master)], capture_output=True, text=True).stdout.split())


class Proxy:
    def __init__(self, url, nginx, write_backends):
        self.url, self.nginx, self.write_backends = url, nginx, write_backends

    def reload(self, backend_ports, timeout=30):
        """Lists these backends and reloads nginx as an operator would (SIGHUP); returns once a
        new worker runs the new configuration."""
        before = workers(self.nginx.pid)
        self.write_backends(backend_ports)
        self.nginx.send_signal(signal.SIGHUP)
        deadline = time.monotonic() + timeout
        while not workers(self.nginx.pid) - before:
            assert self.nginx.poll() is None, f"nginx exited on reload: {self.nginx.stderr.read()}"
            assert time.monotonic() < deadline, "nginx started no worker with the new configuration"
            time.sleep(0.05)
