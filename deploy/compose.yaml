# The container behind nginx with TLS, on one host:
#   FRAMELESS_TOKEN=$(openssl rand -hex 16) docker compose -f deploy/compose.yaml up --build
# Put the certificate pair in deploy/tls/ (fullchain.pem, privkey.pem) first; the browser URL is
# then https://HOST/?token=$FRAMELESS_TOKEN. Only nginx publishes a port.
services:
  frameless:
    build:
      context: ..
      dockerfile: deploy/Dockerfile
    environment:
      FRAMELESS_TOKEN: ${FRAMELESS_TOKEN:?set FRAMELESS_TOKEN}
    # Pages come through nginx: allow its public origin (set FRAMELESS_ORIGIN to https://HOST).
    command: ["--allow-origin", "${FRAMELESS_ORIGIN:-https://localhost}", "--max-view-memory", "3072",
              # nginx bounds each client address; every connection here comes from nginx.
              "--max-connections-per-address", "512"]
    read_only: true
    cap_drop: [ALL]
    security_opt: ["no-new-privileges:true"]
    mem_limit: 4g
    pids_limit: 256
    ulimits:
      nofile: {soft: 4096, hard: 4096}
    restart: unless-stopped
    expose: ["8080"]

  nginx:
    image: nginx:1.22
    depends_on: [frameless]
    ports: ["443:8443"]
    environment:
      FRAMELESS_LISTEN: "8443"
      FRAMELESS_BACKENDS: /etc/nginx/frameless-backends.conf
      FRAMELESS_CONNECTIONS_PER_ADDRESS: "32"
      FRAMELESS_CERT: /etc/nginx/tls/fullchain.pem
      FRAMELESS_KEY: /etc/nginx/tls/privkey.pem
      NGINX_ENVSUBST_FILTER: "^FRAMELESS_"
    volumes:
      - ./nginx/frameless.conf.template:/etc/nginx/templates/frameless.conf.template:ro
      - ./nginx/backends.conf:/etc/nginx/frameless-backends.conf:ro
      - ./tls:/etc/nginx/tls:ro
    read_only: true
    tmpfs: [/var/cache/nginx, /var/run, /etc/nginx/conf.d]
    restart: unless-stopped
