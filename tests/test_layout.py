"""The layout rules of docs/architecture.md that a test can hold: no package
function grows past 60 lines beyond the ones still listed there (a ratchet:
the list may only shrink), and no script imports another."""
import ast
import re

from conftest import ROOT

LIMIT = 60
# (file, function): still over LIMIT lines, to be cut (docs/architecture.md)
STILL_LONG = set()                 # none left (2026-12-20: wall_forces was the last)
# the flagship runs use the fed-channel ladder's runner and reading (2026-12-25)
SCRIPT_IMPORTS = {("flagship", "channel_ladder")}


def long_functions():
    out = set()
    for p in sorted(list(ROOT.glob("mpisph/**/*.py")) + list(ROOT.glob("decomposition/*.py"))):
        for n in ast.walk(ast.parse(p.read_text())):
            if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)) and n.end_lineno - n.lineno + 1 > LIMIT:
                out.add((str(p.relative_to(ROOT)), n.name))
    return out


def test_no_new_function_over_60_lines():
    new = long_functions() - STILL_LONG
    assert not new, f"over {LIMIT} lines: {sorted(new)} (cut them, docs/architecture.md)"
    cut = STILL_LONG - long_functions()
    assert not cut, f"no longer over {LIMIT} lines: {sorted(cut)} (take them off STILL_LONG)"


def test_scripts_import_no_other_script_beyond_the_listed():
    names = {p.stem for p in (ROOT / "scripts").glob("**/*.py")}
    found = set()
    for p in (ROOT / "scripts").glob("**/*.py"):
        for m in re.finditer(r"^\s*(?:import|from)\s+(\w+)", p.read_text(), re.M):
            if m.group(1) in names and m.group(1) != p.stem:
                found.add((p.stem, m.group(1)))
    assert found <= SCRIPT_IMPORTS, sorted(found - SCRIPT_IMPORTS)
