"""Fixtures of the campaign tests: small campaign files written into tmp_path."""

import textwrap

import pytest


@pytest.fixture
def write_campaign(tmp_path):
    """``write_campaign(text, name="c.yaml") -> Path``: a campaign file with ``text``
    (dedented) in the test's temporary folder."""

    def write(text: str, name: str = "c.yaml"):
        path = tmp_path / name
        path.write_text(textwrap.dedent(text))
        return path

    return write
