"""The suite as a package: one version everywhere, a licence file in its metadata, type
markers."""

import importlib.metadata
from pathlib import Path

import pytest

import data_tools
import mcgd_agent
import mcgd_envs
from mcgd_agent.commands.cli import main


def test_every_package_and_the_command_report_the_installed_version(capsys):
    version = importlib.metadata.version("mcgd-suite")
    assert mcgd_envs.__version__ == mcgd_agent.__version__ == data_tools.__version__ == version
    with pytest.raises(SystemExit) as stop:
        main(["--version"])
    assert stop.value.code == 0
    assert capsys.readouterr().out.strip() == f"mcgd-suite {version}"


def test_the_metadata_names_the_mit_licence_and_ships_its_file():
    metadata = importlib.metadata.metadata("mcgd-suite")
    assert metadata["License-Expression"] == "MIT"
    assert "LICENSE" in metadata.get_all("License-File")
    root = Path(__file__).parents[2]
    assert (root / "LICENSE").read_text().startswith("MIT License")


@pytest.mark.parametrize("package", [mcgd_envs, mcgd_agent, data_tools])
def test_every_package_is_marked_typed(package):
    assert (Path(package.__file__).parent / "py.typed").is_file()


def test_the_citation_file_cites_this_version_and_the_mcgd_paper():
    import yaml

    root = Path(__file__).parents[2]
    citation = yaml.safe_load((root / "CITATION.cff").read_text())
    assert citation["cff-version"] == "1.2.0" and citation["type"] == "software"
    assert citation["version"] == importlib.metadata.version("mcgd-suite")
    assert citation["license"] == importlib.metadata.metadata("mcgd-suite")["License-Expression"]
    (paper,) = citation["references"]
    assert paper["title"] == "Graph Diffusion for Robust Multi-Agent Coordination"
    assert [author["family-names"] for author in paper["authors"]] == ["Zeng", "Su", "Wang", "Lin"]
    assert paper["year"] == 2025
