# Sourced by the test scripts: the npm Foxglove WebSocket client
# @foxglove/ws-protocol 0.8.0 (FoxgloveClient, subprotocol
# foxglove.websocket.v1 — what Lichtblick speaks), pinned with its
# dependencies in crates/convoi-live/tests/npm_client/package-lock.json and
# installed there with `npm ci` (node_modules/ is git-ignored). It is the
# independent client of crates/convoi-live/tests/npm_client.rs. Needs Node 20
# or newer and npm. Idempotent: does nothing when the lock file's packages
# are installed already. Exports CONVOI_LIVE_NPM_CLIENT (client.cjs) and
# CONVOI_LIVE_NODE (node, with --experimental-websocket where Node needs it
# for its WebSocket).
LIVE_NPM_DIR="$PWD/crates/convoi-live/tests/npm_client"
LIVE_NPM_STAMP="$LIVE_NPM_DIR/node_modules/.convoi-live-packages"
if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
    echo "scripts/live-test-env.sh: node and npm are needed (Node 20 or newer)" >&2
    return 1
fi
LIVE_NPM_LOCK="$(sha256sum "$LIVE_NPM_DIR/package-lock.json" | cut -d' ' -f1)"
if [ "$(cat "$LIVE_NPM_STAMP" 2>/dev/null)" != "$LIVE_NPM_LOCK" ]; then
    (cd "$LIVE_NPM_DIR" && npm ci --no-audit --no-fund --loglevel=error) \
        || { echo "scripts/live-test-env.sh: npm ci failed in $LIVE_NPM_DIR" >&2; return 1; }
    (cd "$LIVE_NPM_DIR" && node -e '
const v = require("@foxglove/ws-protocol/package.json").version;
if (v !== "0.8.0") { console.error(`@foxglove/ws-protocol ${v}, not 0.8.0`); process.exit(1); }
require("@foxglove/ws-protocol");
') || { echo "scripts/live-test-env.sh: @foxglove/ws-protocol 0.8.0 does not load" >&2; return 1; }
    echo "$LIVE_NPM_LOCK" > "$LIVE_NPM_STAMP"
fi
if node -e 'process.exit(typeof WebSocket === "function" ? 0 : 1)' 2>/dev/null; then
    CONVOI_LIVE_NODE="$(command -v node)"
elif node --experimental-websocket -e 'process.exit(typeof WebSocket === "function" ? 0 : 1)' 2>/dev/null; then
    CONVOI_LIVE_NODE="$(command -v node) --experimental-websocket"
else
    echo "scripts/live-test-env.sh: this node has no WebSocket (Node 20 or newer is needed)" >&2
    return 1
fi
export CONVOI_LIVE_NODE
export CONVOI_LIVE_NPM_CLIENT="$LIVE_NPM_DIR/client.cjs"
