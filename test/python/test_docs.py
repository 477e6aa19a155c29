"""The README's and docs' links lead somewhere: every relative link names a file of the
repository, and every #anchor a heading of the page it points into (GitHub's anchors)."""
import os
import re

import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
PAGES = ["README.md", "CHANGELOG.md"] + [os.path.join("docs", f) for f in sorted(os.listdir(os.path.join(ROOT, "docs")))
                                         if f.endswith(".md")]
LINK = re.compile(r"\]\(([^)\s]+)\)")


def anchors_of(page):
    """GitHub's anchor of each heading: lower case, punctuation dropped, spaces to hyphens."""
    with open(os.path.join(ROOT, page)) as f:
        text = re.sub(r"```.*?```", "", f.read(), flags=re.S)
    headings = re.findall(r"^#+\s+(.*)$", text, flags=re.M)
    return {re.sub(r"[^\w\- ]", "", h.strip().lower()).replace(" ", "-") for h in headings}


def links_of(page):
    with open(os.path.join(ROOT, page)) as f:
        text = re.sub(r"```.*?```", "", f.read(), flags=re.S)
    return [link for link in LINK.findall(text) if not re.match(r"[a-z]+://|mailto:", link)]


@pytest.mark.parametrize("page", PAGES)
def test_every_link_of_a_page_leads_somewhere(page):
    broken = []
    for link in links_of(page):
        path, _, anchor = link.partition("#")
        target = os.path.normpath(os.path.join(os.path.dirname(page), path)) if path else page
        if not os.path.exists(os.path.join(ROOT, target)):
            broken.append(f"{link}: no file {target}")
        elif anchor and target.endswith(".md") and anchor not in anchors_of(target):
            broken.append(f"{link}: no heading #{anchor} in {target}")
    assert not broken, f"{page}: " + "; ".join(broken)
