"""Tests scripts/check-includes on small trees: allowed edges pass, a forbidden edge fails."""
import os
import subprocess
import sys
import tempfile

checker = sys.argv[1]


def make_tree(files):
    root = tempfile.mkdtemp(prefix="rfs-includes-")
    for rel, text in files.items():
        path = os.path.join(root, rel)
        os.makedirs(os.path.dirname(path), exist_ok=True)
        with open(path, "w") as f:
            f.write(text)
    return root


def run(root):
    return subprocess.run([sys.executable, checker, root], capture_output=True, text=True)


failures = 0


def expect(cond, what):
    global failures
    if not cond:
        failures += 1
        print("FAIL:", what)
    else:
        print("ok:", what)


good = make_tree({
    "core/a.h": '#include "core/b.h"\n#include <vector>\n',
    "slam/x.cc": '#include "core/a.h"\n#include "slam/y.h"\n',
    "server/s.cc": '#include "slam/x.h"\n#include "storage/db.h"\n#include "fingerprint/f.h"\n',
    "tests/t.cc": '#include "server/s.h"\n#include "slam/x.h"\n',
})
r = run(good)
expect(r.returncode == 0, f"allowed edges pass (rc={r.returncode}, {r.stderr.strip()})")

bad = make_tree({
    "core/a.h": '#include "core/b.h"\n',
    "slam/x.cc": '#include "core/a.h"\n\n  #  include "storage/db.h"\n',
    "fingerprint/f.cc": '#include "slam/x.h"\n',
})
r = run(bad)
expect(r.returncode == 1, f"forbidden edges fail (rc={r.returncode})")
expect("slam/x.cc:3: module of 'slam' may not include 'storage/'" in r.stderr, "names file, line and edge")
expect("fingerprint/f.cc:1: module of 'fingerprint' may not include 'slam/'" in r.stderr, "second edge")
expect("2 forbidden include edge(s)" in r.stderr, "counts the edges")

tests_may = make_tree({
    "slam/tinyslam_test.cc": '#include "ingest/importers/tum.h"\n',
    "slam/testing/datasets.cc": '#include "ingest/bundle_reader.h"\n',
})
expect(run(tests_may).returncode == 0, "a module's tests and testing/ helpers may use its test-only edges")
tests_may_not = make_tree({
    "slam/dpslam_test.cc": '#include "sim/simulator.h"\n#include "storage/db.h"\n',
    "ingest/testing/bundles.cc": '#include "sim/simulator.h"\n',
    "core/testing/env.cc": '#include "slam/x.h"\n',
})
r = run(tests_may_not)
expect(r.returncode == 1 and "3 forbidden include edge(s)" in r.stderr,
       f"tests outside the declared test-only edges fail ({r.stderr.strip()})")
expect("slam/dpslam_test.cc:2: tests of 'slam' may not include 'storage/'" in r.stderr,
       "a test's edge names file, line and edge")
not_tests = make_tree({"slam/testing_utils.cc": '#include "ingest/bundle_reader.h"\n'})
expect(run(not_tests).returncode == 1, "a library file whose name only mentions testing is checked")

upward = make_tree({"core/a.cc": '#include "cli/app.h"\n'})
expect(run(upward).returncode == 1, "core including server fails")

# The README's module table says what the checker enforces.
import importlib.machinery
import importlib.util
import re

loader = importlib.machinery.SourceFileLoader("check_includes", checker)
spec = importlib.util.spec_from_loader("check_includes", loader)
module = importlib.util.module_from_spec(spec)
loader.exec_module(module)
readme = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(checker))), "README.md")
rows = {}
with open(readme) as f:
    for line in f:
        m = re.match(r"^\| `([a-z]+)/` \| ([^|]*) \| ([^|]*) \|$", line.strip())
        if m and m.group(1) in module.ALLOWED:
            names = lambda text: set() if text.strip() == "-" else {n.strip() for n in text.split(",")}
            rows[m.group(1)] = (names(m.group(2)), names(m.group(3)))
expect(set(rows) == set(module.ALLOWED), f"the README lists every module ({sorted(rows)})")
for name, allowed in module.ALLOWED.items():
    readme_allowed, readme_tests = rows.get(name, (None, None))
    expect(readme_allowed == allowed, f"README: {name} may include {sorted(allowed)}")
    expect(readme_tests == module.TEST_ONLY.get(name, set()),
           f"README: {name}'s tests may also include {sorted(module.TEST_ONLY.get(name, set()))}")

print(f"{failures} failed")
sys.exit(1 if failures else 0)
