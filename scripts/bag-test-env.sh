# Sourced by the test scripts: the Python MCAP / rosbag2 libraries from PyPI —
# mcap (the reader and writer), mcap-ros2-support (ROS 2 CDR decoder and writer
# from .msg text) and rosbags (a pure-Python rosbag2 writer, storage MCAP) — with
# numpy and Pillow at the pins of clip-test-env.sh and dds-test-env.sh, in .venv/
# (git-ignored). They are the independent ROS 2 bag side of the convoi-bag tests.
# Idempotent: does nothing that is already done. Exports CONVOI_BAG_PYTHON (the
# venv's python) and CONVOI_BAG_PEER_DIR (tests/bag: make_bags.py, read_bag.py).
BAG_PIP_PACKAGES="mcap==1.6.0 mcap-ros2-support==0.6.0 rosbags==0.11.9 numpy==2.2.6 pillow==13.0.0"
BAG_STAMP=.venv/.convoi-bag-packages
if [ "$(cat "$BAG_STAMP" 2>/dev/null)" != "$BAG_PIP_PACKAGES" ]; then
    [ -x .venv/bin/python ] || python3 -m venv .venv
    # shellcheck disable=SC2086
    .venv/bin/python -m pip install --quiet --disable-pip-version-check $BAG_PIP_PACKAGES
    # The writers and the decoder import, at the pinned versions.
    .venv/bin/python -c '
import importlib.metadata as md, sys
import mcap.reader, mcap_ros2.decoder, mcap_ros2.writer, rosbags.rosbag2, numpy, PIL
want = dict(p.split("==") for p in sys.argv[1:])
got = {n: md.version(n) for n in want}
sys.exit(0 if got == want else f"version mismatch: {got} != {want}")
' $BAG_PIP_PACKAGES \
        || { echo "scripts/bag-test-env.sh: the bag libraries do not import" >&2; return 1; }
    echo "$BAG_PIP_PACKAGES" > "$BAG_STAMP"
fi
export CONVOI_BAG_PYTHON="$PWD/.venv/bin/python"
export CONVOI_BAG_PEER_DIR="$PWD/tests/bag"
