"""bedscan validate: bad arguments give one line and exit 2 before any packing."""

from bedscan.cli import main


def test_cli_bad_input(tmp_path, capsys):
    assert main(["validate", "--out", str(tmp_path), "--resolutions", "8,x"]) == 2
    assert "--resolutions '8,x'" in capsys.readouterr().err
    assert main(["validate", "--out", str(tmp_path), "--beds", "NOPE"]) == 2
    assert "NOPE.toml" in capsys.readouterr().err
