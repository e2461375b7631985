"""mbs/cli/options.py: options renamed so that one name has one meaning (issue 21: ``--segment`` was seconds
in ``run`` and metres, of two different things, in ``assess`` and ``profile``)."""
import pytest

from mbs.cli import build_parser

RENAMED = [
    (["run"], "--segment-s", "segment_s", "the Welch segment length in seconds"),
    (["assess", "p.txt"], "--segment-m", "segment_m", "the section length in metres"),
    (["profile", "iri", "p.txt"], "--segment-m", "segment_m", "the IRI segment length in metres"),
    (["profile", "psd", "p.txt", "--out", "o"], "--welch-segment-m", "welch_segment_m", "the Welch segment length in metres"),
    (["profile", "fit", "p.txt", "--out", "o", "--model", "asphalt"], "--welch-segment-m", "welch_segment_m", "the Welch segment length in metres"),
]


@pytest.mark.parametrize("command, new, dest, meaning", RENAMED)
def test_old_segment_spelling_still_works_with_one_warning_line(capsys, command, new, dest, meaning):
    argv = [*command, "--segment", "30"]
    args = build_parser(argv).parse_args(argv)
    assert getattr(args, dest) == 30.0
    err = capsys.readouterr().err
    assert err == f"taxisim: warning: --segment is deprecated; use {new} ({meaning})\n"
    argv = [*command, new, "40"]
    assert getattr(build_parser(argv).parse_args(argv), dest) == 40.0
    assert capsys.readouterr().err == ""


@pytest.mark.parametrize("command, new, dest, meaning", RENAMED)
def test_the_default_is_the_new_options_and_the_old_spelling_is_not_in_the_help(capsys, command, new, dest, meaning):
    parser = build_parser(command)
    default = getattr(parser.parse_args(command), dest)
    with pytest.raises(SystemExit):
        build_parser([*command, "--help"]).parse_args([*command, "--help"])
    text = capsys.readouterr().out
    assert new in text and "--segment " not in text.replace(new, "")
    assert default == {"segment_s": None, "segment_m": 100.0, "welch_segment_m": None}[dest]
