"""Text a file brings (``created_by``, the quality) is printed with its control characters
escaped, so a dataset from someone else cannot rewrite the terminal that shows its card."""

from __future__ import annotations

import shutil

import h5py

from data_tools.common.terminal_text import printable
from mcgd_agent.commands.cli import main

HOSTILE = "mcgd data generate\x1b[2J\x1b]0;owned\x07\r\u202eexpert"


def test_control_and_format_characters_are_escaped():
    text = printable(HOSTILE)
    assert "\x1b" not in text and "\r" not in text and "\u202e" not in text and "\x07" not in text
    assert text == "mcgd data generate\\x1b[2J\\x1b]0;owned\\x07\\r\\u202eexpert"
    assert printable("ä ± 1\n2", keep_newlines=True) == "ä ± 1\n2"


def test_the_dataset_card_shows_no_control_character(dataset_path, tmp_path, capsys):
    path = tmp_path / "hostile.h5"
    shutil.copy(dataset_path, path)
    with h5py.File(path, "a") as file:
        file.attrs["created_by"] = HOSTILE
    assert main(["data", "info", str(path)]) == 0
    shown = capsys.readouterr().out
    assert "\\x1b[2J" in shown
    assert not any(character in shown for character in "\x1b\x07\r\u202e")
