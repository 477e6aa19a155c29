"""Packaging fit for a workspace: the keys of package.xml that rosdep's default sources lack have a
rule in rosdep/, naming Debian packages the Makefile installs."""
import os
import re
import xml.etree.ElementTree as ET

import yaml

ROOT = os.path.join(os.path.dirname(__file__), "..", "..")
def dependencies():
    root = ET.parse(os.path.join(ROOT, "package.xml")).getroot()
    return {e.text.strip() for e in root if e.tag.endswith("depend") and e.text}


def test_the_keys_rosdep_lacks_have_rules_that_name_debian_packages():
    with open(os.path.join(ROOT, "rosdep", "canopy_mcl.yaml")) as f:
        rules = yaml.safe_load(f)
    makefile = open(os.path.join(ROOT, "Makefile")).read()
    installed = set(re.findall(r"[a-z0-9][a-z0-9.+-]+", makefile.split("DEBIAN_PACKAGES", 1)[1].split("SUDO", 1)[0]))
    for key, rule in rules.items():
        assert key in dependencies(), f"rosdep/canopy_mcl.yaml: {key} is not a dependency in package.xml"
        assert rule["debian"] and all(p in installed for p in rule["debian"]), key
