# Used by catkin_python_setup() only; do not run it by hand.
from catkin_pkg.python_setup import generate_distutils_setup
from setuptools import setup

setup(**generate_distutils_setup(packages=["canopy_mcl", "canopy_mcl.perception", "canopy_mcl.localization", "canopy_mcl.experiments",
                                           "canopy_mcl.campaigns", "canopy_mcl.ros", "canopy_mcl.synthetic", "canopy_mcl.cli"],
                                 package_dir={"": "src"}))
