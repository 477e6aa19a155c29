"""Shared fixtures: small synthetic orchards, made once per test session."""
import os

import pytest

from canopy_mcl.synthetic import DatasetRequest, OrchardSpec, write_dataset

REAL_DATA = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", "..", "shared",
                                         "data", "real"))


def _quiet(_):
    pass


@pytest.fixture(scope="session")
def default_orchard(tmp_path_factory):
    """The demo's orchard (default spec, bare soil), 4 snapshots at map resolution."""
    out = tmp_path_factory.mktemp("default_orchard")
    gt = write_dataset(DatasetRequest(out_dir=str(out), seed=1, snapshots=4), progress=_quiet)
    return str(out), gt


@pytest.fixture(scope="session")
def grass_orchard(tmp_path_factory):
    out = tmp_path_factory.mktemp("grass_orchard")
    gt = write_dataset(DatasetRequest(out_dir=str(out), seed=1, snapshots=2,
                                      spec=OrchardSpec(ground_cover="grass")), progress=_quiet)
    return str(out), gt


@pytest.fixture
def write_geotiff():
    """write(path, planes (bands, H, W), epsg, geotransform, dtype=GDT_Byte, nodata=None,
    interp=None, colour_table=None) -> path: a GeoTIFF as orthophoto tools write one (GDAL)."""
    gdal, osr = pytest.importorskip("osgeo.gdal"), pytest.importorskip("osgeo.osr")

    def write(path, planes, epsg, geotransform, dtype=gdal.GDT_Byte, nodata=None, interp=None, colour_table=None):
        bands, h, w = planes.shape
        ds = gdal.GetDriverByName("GTiff").Create(str(path), w, h, bands, dtype)
        ds.SetGeoTransform(geotransform)
        srs = osr.SpatialReference()
        srs.ImportFromEPSG(epsg)
        ds.SetProjection(srs.ExportToWkt())
        for i in range(bands):
            band = ds.GetRasterBand(i + 1)
            band.WriteArray(planes[i])
            if nodata is not None:
                band.SetNoDataValue(nodata)
            if interp:
                band.SetColorInterpretation(interp[i])
            if colour_table is not None:
                band.SetColorTable(colour_table)
        ds.FlushCache()
        return str(path)
    return write


@pytest.fixture
def real_data():
    if not os.path.isdir(REAL_DATA):
        pytest.skip(f"real orchard data not found at {REAL_DATA} (only present in CI and on "
                    "developer machines; see shared/data/README.md)")
    return REAL_DATA


def _free_port():
    import socket
    with socket.socket() as s:
        s.bind(("localhost", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def roscore(tmp_path_factory):
    """A roscore of the test's own (a free port, its own ROS_HOME); yields the environment the
    test's ROS processes (roslaunch, rosbag) run with."""
    import subprocess
    import time
    port = _free_port()
    env = dict(os.environ, ROS_MASTER_URI=f"http://localhost:{port}",
               ROS_HOME=str(tmp_path_factory.mktemp("ros_home")))
    core = subprocess.Popen(["roscore", "-p", str(port)], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.time() + 30
    while subprocess.run(["rosparam", "get", "/run_id"], env=env, capture_output=True).returncode != 0:
        if time.time() > deadline or core.poll() is not None:
            core.kill()
            pytest.fail("roscore did not start within 30 s")
        time.sleep(0.3)
    yield env
    import signal
    os.killpg(core.pid, signal.SIGINT)
    try:
        core.wait(15)
    except subprocess.TimeoutExpired:
        os.killpg(core.pid, signal.SIGKILL)
