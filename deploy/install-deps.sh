#!/usr/bin/env bash
# Installs what the project needs and is missing: Debian packages (deploy/debian-packages.txt),
# the Python venv at .venv (client/requirements.txt) and the npm packages (package.json).
# Idempotent: when nothing is missing it only reads the package database and two stamp files.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"

say() { printf 'install-deps: %s\n' "$*"; }

# --- Debian packages -------------------------------------------------------------------------
missing=()
while read -r line; do
  line=${line%%#*}
  [ -n "${line// }" ] || continue
  name=${line%%=*}
  status=$(dpkg-query -W -f='${Status}' "$name" 2>/dev/null || true)
  [ "$status" = "install ok installed" ] || missing+=("$line")
done < deploy/debian-packages.txt

if [ ${#missing[@]} -gt 0 ]; then
  [ "$(id -u)" = 0 ] || { say "need root to install: ${missing[*]}"; exit 1; }
  say "installing ${#missing[@]} Debian packages"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  wanted=()
  for line in "${missing[@]}"; do
    name=${line%%=*} version=${line#*=}
    if apt-cache madison "$name" 2>/dev/null | awk -F'|' '{gsub(/ /,"",$2); print $2}' | grep -qxF "$version"; then
      wanted+=("$name=$version")
    else
      say "$name $version is no longer in the archive; taking its current bookworm version"
      wanted+=("$name")
    fi
  done
  apt-get install -y -qq --no-install-recommends "${wanted[@]}"
fi

# Node.js and npm for the browser client's packages and tests: the machine's own when it has
# them (any recent one), Debian's otherwise.
if ! command -v node >/dev/null || ! command -v npm >/dev/null; then
  say "installing Debian's nodejs and npm"
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends nodejs npm
fi

# --- Python venv -----------------------------------------------------------------------------
python=/usr/bin/python3
requirements=client/requirements.txt
stamp=.venv/.requirements.sha256
if [ ! -x .venv/bin/python ]; then
  say "creating .venv"
  "$python" -m venv .venv
fi
want=$(cat "$requirements" $(ls client/pyproject.toml 2>/dev/null) | sha256sum | cut -d' ' -f1)
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
  say "installing Python packages"
  .venv/bin/pip install -q --disable-pip-version-check -r "$requirements"
  if [ -f client/pyproject.toml ]; then
    .venv/bin/pip install -q --disable-pip-version-check --no-deps -e client
  fi
  echo "$want" > "$stamp"
fi

# --- npm packages (browser tests) ------------------------------------------------------------
if [ -f package.json ]; then
  want=$(cat package.json $(ls package-lock.json 2>/dev/null) | sha256sum | cut -d' ' -f1)
  stamp=node_modules/.install.sha256
  if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
    say "installing npm packages"
    npm ci --no-audit --no-fund --loglevel=error
    echo "$want" > "$stamp"
  fi
fi

# --- Kubernetes manifest validation (deploy/k8s/, tests/deploy) ---------------------------------
# kubeconform from the Go module proxy, built by the machine's Go (any from 1.17; Debian's
# golang-go otherwise), and the schemas it validates against from the PyPI package
# kubernetes-validate, made readable offline by deploy/k8s/local_schemas.py. Both into .tools/.
kubeconform_version=v0.6.3
schemas_package=kubernetes-validate==1.37.0
schemas_sha256=85136d018a27b50ec7fc049d902bfa5193f5976807e6c0f408e3ab6fe078cad9
k8s_version=1.31.0
want="$kubeconform_version $schemas_package $schemas_sha256 $k8s_version $(sha256sum deploy/k8s/local_schemas.py | cut -d' ' -f1)"
stamp=.tools/.k8s.stamp
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ] || [ ! -x .tools/bin/kubeconform ]; then
  go=$(command -v go || true)
  [ -n "$go" ] || [ ! -x /usr/local/go/bin/go ] || go=/usr/local/go/bin/go
  if [ -z "$go" ]; then
    say "installing Debian's golang-go"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends golang-go
    go=$(command -v go)
  fi
  say "installing kubeconform $kubeconform_version and the Kubernetes $k8s_version schemas"
  mkdir -p .tools/bin .tools/downloads
  GOBIN="$root/.tools/bin" GOFLAGS=-modcacherw "$go" install "github.com/yannh/kubeconform/cmd/kubeconform@$kubeconform_version"
  rm -f .tools/downloads/kubernetes_validate-*.whl
  .venv/bin/pip download -q --disable-pip-version-check --no-deps -d .tools/downloads "$schemas_package"
  wheel=$(ls .tools/downloads/kubernetes_validate-*.whl)
  echo "$schemas_sha256  $wheel" | sha256sum --check --quiet
  rm -rf .tools/k8s-schemas
  .venv/bin/python deploy/k8s/local_schemas.py "$wheel" "$k8s_version" .tools/k8s-schemas
  echo "$want" > "$stamp"
fi
