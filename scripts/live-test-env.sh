# Sourced by the test scripts: the npm Foxglove WebSocket client
# @foxglove/ws-protocol 0.8.0 (FoxgloveClient; it offers foxglove.websocket.v1
# — what Lichtblick speaks — or whatever subprotocols the test passes) on the
# npm `ws` WebSocket, and the ROS 2 CDR writer and message definitions the
# Foxglove 3D panel publishes with (@foxglove/rosmsg2-serialization,
# @foxglove/rosmsg-msgs-common), pinned with their dependencies in
# crates/convoi-live/tests/npm_client/package-lock.json and installed there
# with `npm ci` (node_modules/ is git-ignored). It is the independent client of
# crates/convoi-live/tests/npm_client.rs and convoi-daemon/tests/live_goals.rs.
# Needs Node 18 or newer and npm
# (Debian's nodejs and npm are installed when missing). Idempotent: does
# nothing when the lock file's packages are installed already. Exports
# CONVOI_LIVE_NODE (node) and CONVOI_LIVE_NPM_CLIENT (client.cjs).
LIVE_NPM_DIR="$PWD/crates/convoi-live/tests/npm_client"
LIVE_NPM_STAMP="$LIVE_NPM_DIR/node_modules/.convoi-live-packages"
if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq nodejs npm >/dev/null \
        || { echo "scripts/live-test-env.sh: node and npm are needed (Debian: apt-get install nodejs npm)" >&2; return 1; }
fi
LIVE_NPM_LOCK="$(sha256sum "$LIVE_NPM_DIR/package-lock.json" | cut -d' ' -f1)"
if [ "$(cat "$LIVE_NPM_STAMP" 2>/dev/null)" != "$LIVE_NPM_LOCK" ]; then
    (cd "$LIVE_NPM_DIR" && npm ci --no-audit --no-fund --loglevel=error) \
        || { echo "scripts/live-test-env.sh: npm ci failed in $LIVE_NPM_DIR" >&2; return 1; }
    (cd "$LIVE_NPM_DIR" && node -e '
const v = require("@foxglove/ws-protocol/package.json").version;
if (v !== "0.8.0") { console.error(`@foxglove/ws-protocol ${v}, not 0.8.0`); process.exit(1); }
require("@foxglove/ws-protocol");
require("@foxglove/rosmsg2-serialization");
require("@foxglove/rosmsg-msgs-common");
require("ws");
') || { echo "scripts/live-test-env.sh: @foxglove/ws-protocol 0.8.0, the ROS 2 serialization or ws does not load" >&2; return 1; }
    echo "$LIVE_NPM_LOCK" > "$LIVE_NPM_STAMP"
fi
CONVOI_LIVE_NODE="$(command -v node)"
export CONVOI_LIVE_NODE
export CONVOI_LIVE_NPM_CLIENT="$LIVE_NPM_DIR/client.cjs"
