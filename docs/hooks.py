"""MkDocs hooks: the settings reference generated from the config dataclasses, and results/ published as is.

A line `<!-- config: module.Class [--flag.prefix.] -->` in a page becomes that class's settings table
(`lerobot_embodisteer.config_reference`), so the docs cannot drift from the code; the repository's `results/`
folder (tables, plots) is added to the site under `results/`, so pages link to it by its repository path.
"""

from __future__ import annotations

import re
from pathlib import Path

from mkdocs.structure.files import File

from lerobot_embodisteer.config_reference import markdown_table, resolve

ROOT = Path(__file__).resolve().parent.parent
_MARKER = re.compile(r"^<!-- config: (\S+)(?: (\S+))? -->$", re.MULTILINE)


def on_files(files, config):
    """Add results/**/*.md, its plots and its JSON (and JSON-lines) records to the site."""
    for path in sorted((ROOT / "results").rglob("*")):
        if path.suffix in (".md", ".png", ".json", ".jsonl") and path.is_file():
            files.append(
                File(str(path.relative_to(ROOT)), str(ROOT), config["site_dir"], config["use_directory_urls"])
            )
    return files


def on_page_markdown(markdown, page, config, files):
    """Replace each config marker with the generated table."""
    return _MARKER.sub(lambda m: markdown_table(resolve(m[1]), m[2] or ""), markdown)
