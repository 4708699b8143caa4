# Sourced by the test scripts: Eclipse Cyclone DDS for Python from the PyPI wheel
# (the wheel bundles the C library, libddsc 11.0.1: nothing from Debian is
# needed), with numpy and Pillow at the pins of clip-test-env.sh, in .venv/
# (git-ignored). It is the independent ROS 2 peer of the convoi-msgs (CDR) and convoi-daemon (DDS) tests.
# Idempotent: does nothing that is already done. Exports CONVOI_DDS_PYTHON (the
# venv's python) and CONVOI_DDS_PEER_DIR (tests/dds: peer.py, cdr_golden.py,
# cyclone-lo.xml, the loopback-only Cyclone config every DDS test process uses).
DDS_PIP_PACKAGES="cyclonedds==11.0.1 numpy==2.2.6 pillow==13.0.0"
DDS_STAMP=.venv/.convoi-dds-packages
if [ "$(cat "$DDS_STAMP" 2>/dev/null)" != "$DDS_PIP_PACKAGES" ]; then
    [ -x .venv/bin/python ] || python3 -m venv .venv
    # shellcheck disable=SC2086
    .venv/bin/python -m pip install --quiet --disable-pip-version-check $DDS_PIP_PACKAGES
    # The bundled libddsc loads and the IDL types build (no network: nothing is created).
    .venv/bin/python -c 'import sys; sys.path.insert(0, "tests/dds"); import cyclonedds.domain, ros_msgs' \
        || { echo "scripts/dds-test-env.sh: cyclonedds does not import" >&2; return 1; }
    echo "$DDS_PIP_PACKAGES" > "$DDS_STAMP"
fi
export CONVOI_DDS_PYTHON="$PWD/.venv/bin/python"
export CONVOI_DDS_PEER_DIR="$PWD/tests/dds"
