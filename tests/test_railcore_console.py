"""railcore.console: the command-line layer's log routing (INFO as bare lines on stdout, warnings on stderr)."""

import logging

import pytest

from railcore import console


@pytest.fixture
def configured():
    console.configure()
    yield
    console.unconfigure()


def test_info_on_stdout_warning_on_stderr(configured, capsys):
    logging.getLogger("scenarios.runner").info("analysis   status")
    logging.getLogger("track_fe.x").warning("careful")
    logging.getLogger("other_library").info("not ours")
    out, err = capsys.readouterr()
    assert out == "analysis   status\n"
    assert err == "careful\n"


def test_info_stream_stderr_and_idempotent(capsys):
    console.configure()
    console.configure(info_stream="stderr")
    try:
        logging.getLogger("cosim.participant").info("[track] built")
    finally:
        console.unconfigure()
    out, err = capsys.readouterr()
    assert out == "" and err == "[track] built\n"


def test_without_configure_info_is_silent(capsys):
    logging.getLogger("scenarios.runner").info("quiet")
    assert capsys.readouterr() == ("", "")


def test_bad_stream_name():
    with pytest.raises(ValueError, match="info_stream"):
        console.configure(info_stream="file")
