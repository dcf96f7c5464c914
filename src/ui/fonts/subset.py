"""Makes UbuntuLight-derivative-lagrange-lab.ttf, the app's one font, from egui's Ubuntu-Light.ttf.

    pip install fonttools
    python3 src/ui/fonts/subset.py ~/.cargo/registry/src/*/epaint_default_fonts-0.37.*/fonts/Ubuntu-Light.ttf

Why: the font is the largest single item in the web module. This keeps Latin (with its
extensions), Greek, punctuation, super- and subscripts, arrows, mathematical operators and
geometric shapes, with kerning and ligatures; it drops Cyrillic, the extended Latin and Greek
blocks, the TrueType hinting instructions (egui's auto-hinter hints the outlines instead), and the
device-metric and glyph-name tables. 362 kB becomes 96 kB (171 kB to 41 kB gzipped).

The Ubuntu Font Licence (UFL.txt, next to this file) asks a modified font that is not
substantially changed to keep the original name with "derivative X" appended: the family is
"Ubuntu Light derivative lagrange-lab".
"""

import sys
from pathlib import Path

from fontTools import subset
from fontTools.ttLib import TTFont

UNICODES = "U+0000-024F,U+0370-03FF,U+2000-22FF,U+25A0-25FF"
NAME = "Ubuntu Light derivative lagrange-lab"
POSTSCRIPT = "UbuntuLight-derivative-lagrange-lab"

source = sys.argv[1]
out = Path(__file__).with_name(POSTSCRIPT + ".ttf")
options = subset.Options()
options.layout_features = ["*"]
options.hinting = False
options.glyph_names = False
options.drop_tables += ["hdmx", "VDMX"]
font = TTFont(source)
subsetter = subset.Subsetter(options)
subsetter.populate(unicodes=subset.parse_unicodes(UNICODES))
subsetter.subset(font)
names = font["name"]
version = names.getDebugName(5)
for record in list(names.names):
    if record.nameID in (1, 4, 16):
        record.string = NAME
    elif record.nameID == 3:
        record.string = f"{version};{POSTSCRIPT}"
    elif record.nameID == 6:
        record.string = POSTSCRIPT
font.save(out)
print(out, out.stat().st_size, "bytes")
