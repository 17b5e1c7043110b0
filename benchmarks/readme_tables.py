"""
Put a benchmark's table into README.md between its markers.

So the README's figures are the last run's and never typed in: ``<!-- bench:NAME:begin -->`` ...
``<!-- bench:NAME:end -->``.
"""
import os
import re

README = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "README.md")


def replace_block(name, text, path=README):
    """Replace the text between the markers of ``name`` in ``path``; False if they are missing."""
    begin, end = f"<!-- bench:{name}:begin -->", f"<!-- bench:{name}:end -->"
    with open(path) as f:
        doc = f.read()
    pattern = re.compile(re.escape(begin) + ".*?" + re.escape(end), re.S)
    if not pattern.search(doc):
        return False
    doc = pattern.sub(lambda _m: f"{begin}\n{text.strip()}\n{end}", doc)
    with open(path, "w") as f:
        f.write(doc)
    return True
