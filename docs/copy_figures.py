"""Copy the figures of a reproduction into the documentation, as small PNGs.

    taichi-pend reproduce --out results            # the full size (minutes); --model both for both models
    python docs/copy_figures.py results            # -> docs/figures/*.png, report.rst, provenance.json
    taichi-pend reproduce --only beyond --model both --out results-beyond
    python docs/copy_figures.py results-beyond --dest docs/figures/beyond   # the "Beyond the paper" page

Reads a ``taichi-pend reproduce --out DIR`` folder and writes to ``docs/figures/``:

* every ``DIR/*.png``, downsized to at most ``--width`` pixels and quantised to 256 colours
  (tens of kB each; the NetCDF data and the PDFs are not copied);
* ``report.rst``: ``DIR/report.md`` (our numbers beside the paper's, the figures in their
  places) as reStructuredText, which the "Reproducing the paper" page includes;
* ``provenance.json``: the size (quick or full), the models, the package version, the git commit
  and the date, which the page states above the figures (a quick-size run is flagged there as a
  placeholder).

The figures of the previous copy (those its ``provenance.json`` lists) are removed first.
"""

from __future__ import annotations

import argparse
import datetime
import json
import re
import subprocess
import sys
from pathlib import Path

from _ext.markdown_rst import markdown_rst

HERE = Path(__file__).resolve().parent
DEST = HERE / "figures"


def downsize(src: Path, dest: Path, width: int) -> None:
    """``src`` at most ``width`` pixels wide, as a 256-colour PNG."""
    from PIL import Image

    with Image.open(src) as im:
        im = im.convert("RGB")
        if im.width > width:
            im = im.resize((width, round(im.height * width / im.width)), Image.Resampling.LANCZOS)
        im.quantize(colors=256, method=Image.Quantize.MEDIANCUT).save(dest, optimize=True)


def report_rst(markdown: str, figures_url: str = "/figures") -> str:
    """``report.md`` as reStructuredText (:func:`markdown_rst.markdown_rst`): its ``##`` headings
    as subsections, its pipe tables as ``list-table``, its images as figures from ``figures_url``."""
    return markdown_rst(markdown, figures_url)


def _git_commit() -> str | None:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=HERE, capture_output=True,
                              text=True, check=True).stdout.strip() or None
    except (OSError, subprocess.CalledProcessError):
        return None


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("source", type=Path, help="the folder `taichi-pend reproduce --out` wrote")
    parser.add_argument("--dest", type=Path, default=DEST, help="default docs/figures/")
    parser.add_argument("--width", type=int, default=900, help="largest width in pixels (default 900)")
    args = parser.parse_args(argv)
    report = args.source / "report.md"
    if not report.is_file():
        parser.error(f"{report} does not exist: run `taichi-pend reproduce --out {args.source}` first")
    markdown = report.read_text(encoding="utf-8")
    m = re.match(r"# Reproduction report \((quick|full) size\)", markdown)
    if not m:
        parser.error(f"{report}: its first line does not say the size ('# Reproduction report (full size)')")
    pngs = sorted(args.source.glob("*.png"))
    referenced = {Path(name).name for name in re.findall(r"!\[.*?\]\((.+?)\)", markdown)}
    missing = sorted(referenced - {p.name for p in pngs})
    if missing:
        parser.error(f"{report} shows figures that are not in {args.source}: {', '.join(missing)}")
    args.dest.mkdir(parents=True, exist_ok=True)
    previous = args.dest / "provenance.json"
    if previous.is_file():  # the figures of the previous copy go; PNGs put there by hand stay
        for name in json.loads(previous.read_text(encoding="utf-8")).get("figures", []):
            (args.dest / name).unlink(missing_ok=True)
    for old in [args.dest / "report.rst", previous]:
        old.unlink(missing_ok=True)
    total = 0
    for png in pngs:
        downsize(png, args.dest / png.name, args.width)
        total += (args.dest / png.name).stat().st_size
    try:  # the figures' address on the site: their folder under docs/
        url = "/" + args.dest.resolve().relative_to(HERE).as_posix()
    except ValueError:
        url = "/figures"
    (args.dest / "report.rst").write_text(report_rst(markdown, url), encoding="utf-8")
    from taichi_pend import __version__

    provenance = {
        "size": m[1],
        "models": sorted({p.stem.rsplit("-", 1)[-1] for p in pngs}),
        "figures": [p.name for p in pngs],
        "version": __version__,
        "commit": _git_commit(),
        "copied": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d"),
    }
    (args.dest / "provenance.json").write_text(json.dumps(provenance, indent=1) + "\n", encoding="utf-8")
    print(f"wrote {len(pngs)} figures ({total / 1024:.0f} kB), report.rst and provenance.json "
          f"({m[1]} size) to {args.dest}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
