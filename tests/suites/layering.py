#!/usr/bin/env python3
"""The include graph of the sources: the layers depend one way.

usage: layering.py [MARIE_BINARY] [--root DIR]   (the binary is not used)

Reads every .cpp, .hpp, .def and .hpp.in file under the source folders of DIR
(default: the repository holding this script), resolves `#include "..."` and
`#include <marie/...>` to files, and fails, naming the files and lines, when
  - files include each other in a cycle;
  - folders do (worlds/hallway counts as worlds, include/marie as include);
  - a folder includes one that is not below it (LAYERS: a folder may include
    the folders it names and, through them, theirs);
  - a study includes the hallway's own headers: it sees the hallway world
    through runtime::Observable (runtime/observable.hpp);
  - a public header (include/marie) includes anything but <marie/...> and the
    standard library;
  - runtime/, or a file it includes, includes Eigen or a socket header;
  - `dynamic_cast` names a concrete world (a class derived from World)
    outside worlds/.
Then prints the folder graph. Before the tree, the checks run on small trees
with one planted fault each, so that a checker that finds nothing fails too.
"""
import os
import re
import sys
import tempfile

FOLDERS = ["diagnostics", "grammar", "ir", "compiler", "format", "runtime", "worlds", "net", "remote",
           "study", "lsp", "monitor", "driver", "include"]
EXTENSIONS = (".cpp", ".hpp", ".def", ".hpp.in")

# What each folder may include besides itself; what those may include, it
# may too. The public headers are the bottom: every layer may use them.
LAYERS = {
    "include": [],
    "diagnostics": ["include"],
    "ir": ["diagnostics"],
    "grammar": ["ir"],
    "compiler": ["grammar"],
    "format": ["compiler"],
    "runtime": ["ir", "diagnostics", "include"],
    "worlds": ["runtime", "compiler"],
    "net": ["diagnostics"],
    "remote": ["runtime", "net"],
    "study": ["runtime", "worlds"],
    "lsp": ["compiler", "format"],
    "monitor": ["runtime", "net"],
    "driver": [f for f in FOLDERS if f != "driver"],
}
# Sub-folders some layers must not reach into, though their folder is allowed,
# and the way they should go instead.
PRIVATE = {"study": [("worlds/hallway/", "sees the hallway world through runtime::Observable")]}
# Headers runtime/ must not reach: the runtime runs on a robot without them.
RUNTIME_FORBIDDEN = [(re.compile(r"^(Eigen|eigen3|unsupported/Eigen)/"), "Eigen"),
                     (re.compile(r"^(sys/socket\.h|sys/un\.h|netinet/|arpa/inet\.h|netdb\.h)"),
                      "a socket header")]
STANDARD_HEADERS = set("""
algorithm any array atomic barrier bit bitset cassert cctype cerrno cfenv cfloat charconv chrono
cinttypes climits clocale cmath codecvt compare complex concepts condition_variable coroutine
csetjmp csignal cstdarg cstddef cstdint cstdio cstdlib cstring ctime cuchar cwchar cwctype deque
exception execution expected filesystem format forward_list fstream functional future
initializer_list iomanip ios iosfwd iostream istream iterator latch limits list locale map
memory memory_resource mutex new numbers numeric optional ostream print queue random ranges
ratio regex scoped_allocator semaphore set shared_mutex source_location span spanstream sstream
stack stacktrace stdexcept stop_token streambuf string string_view syncstream system_error
thread tuple type_traits typeindex typeinfo unordered_map unordered_set utility valarray variant
vector version
assert.h ctype.h errno.h float.h inttypes.h limits.h locale.h math.h setjmp.h signal.h stdarg.h
stddef.h stdint.h stdio.h stdlib.h string.h time.h uchar.h wchar.h wctype.h
""".split())

INCLUDE = re.compile(r'^[ \t]*#[ \t]*include[ \t]*([<"])([^>"\n]+)[>"]', re.MULTILINE)
CLASS = re.compile(r"\b(?:class|struct)\s+(\w+)(?:\s+final)?\s*:\s*([^{;]+)\{")
CAST = re.compile(r"\bdynamic(?:_pointer)?_cast\s*<\s*(?:const\s+)?((?:\w+::)*)(\w+)")


def strip(text, strings):
    """`text` with comments (and, if `strings`, string and character
    literals) blanked out; newlines stay, so line numbers do too."""
    out, i, n = [], 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            end = text.find("\n", i)
            end = n if end < 0 else end
            out.append(" " * (end - i))
            i = end
        elif text.startswith("/*", i):
            end = text.find("*/", i + 2)
            end = n if end < 0 else end + 2
            out.append(re.sub(r"[^\n]", " ", text[i:end]))
            i = end
        elif c == "R" and text.startswith('R"', i) and (i == 0 or not text[i - 1].isalnum()):
            open_paren = text.find("(", i + 2)
            delimiter = ")" + text[i + 2:open_paren] + '"'
            end = text.find(delimiter, open_paren)
            end = n if end < 0 else end + len(delimiter)
            out.append(re.sub(r"[^\n]", " ", text[i:end]) if strings else text[i:end])
            i = end
        elif c in "\"'" and not (c == "'" and i > 0 and text[i - 1].isalnum()):
            # A quote after a digit or a letter is a digit separator (1'000) or u8'x'.
            j = i + 1
            while j < n and text[j] != c and text[j] != "\n":
                j += 2 if text[j] == "\\" else 1
            j = min(j + 1, n)
            out.append(c + " " * (j - i - 2) + c if strings and j - i >= 2 else text[i:j])
            i = j
        else:
            out.append(c)
            i += 1
    return "".join(out)


def folder_of(path):
    """The layer of a file: its top folder (worlds/hallway is worlds)."""
    return path.split("/", 1)[0]


def line_of(text, offset):
    return text.count("\n", 0, offset) + 1


class Tree:
    """The source files of a tree and what each includes."""

    def __init__(self, root):
        self.root = root
        self.texts = {}  # path relative to root -> text
        for folder in FOLDERS:
            for base, _, names in os.walk(os.path.join(root, folder)):
                for name in names:
                    if name.endswith(EXTENSIONS):
                        path = os.path.relpath(os.path.join(base, name), root).replace(os.sep, "/")
                        with open(os.path.join(root, path), encoding="utf-8") as f:
                            self.texts[path] = f.read()
        self.edges = {path: [] for path in self.texts}  # path -> [(line, included path)]
        self.system = {path: [] for path in self.texts}  # path -> [(line, <header>)]
        self.problems = []
        for path, text in sorted(self.texts.items()):
            code = strip(text, strings=False)
            for match in INCLUDE.finditer(code):
                line = line_of(code, match.start())
                quoted, name = match.group(1) == '"', match.group(2).strip()
                if quoted or name.startswith("marie/"):
                    target = self.resolve(path, name, quoted)
                    if target is None:
                        spelled = f'"{name}"' if quoted else f"<{name}>"
                        self.problems.append(f"{path}:{line}: `#include {spelled}` names no "
                                             "source file")
                    else:
                        self.edges[path].append((line, target, quoted))
                else:
                    self.system[path].append((line, name))

    def resolve(self, path, name, quoted):
        bases = [os.path.dirname(path), "", "include"] if quoted else ["include"]
        for base in bases:
            candidate = os.path.normpath(os.path.join(base, name)).replace(os.sep, "/")
            for found in (candidate, candidate + ".in"):
                if found in self.texts:
                    return found
        return None


def find_cycles(graph):
    """The strongly connected components of `graph` that hold a cycle, each
    as one cycle through it: a list of nodes, the first repeated at the end."""
    index, low, stack, on_stack, components = {}, {}, [], set(), []

    def connect(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                connect(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = set()
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.add(w)
                if w == v:
                    break
            if len(component) > 1 or v in graph.get(v, ()):
                components.append(component)

    sys.setrecursionlimit(max(1000, 4 * len(graph) + 100))
    for v in sorted(graph):
        if v not in index:
            connect(v)
    cycles = []
    for component in components:
        start = min(component)
        # The shortest way back to `start` inside the component.
        previous, frontier = {start: None}, [start]
        while frontier and start not in [w for v in frontier for w in graph[v]]:
            following = []
            for v in frontier:
                for w in sorted(graph[v]):
                    if w in component and w not in previous:
                        previous[w] = v
                        following.append(w)
            frontier = following
        last = next(v for v in frontier if start in graph[v])
        path = []
        while last is not None:
            path.append(last)
            last = previous[last]
        cycles.append(path[::-1] + [start])
    return cycles


def allowed_folders(folder):
    allowed, pending = set(), list(LAYERS.get(folder, []))
    while pending:
        f = pending.pop()
        if f not in allowed:
            allowed.add(f)
            pending.extend(LAYERS.get(f, []))
    return allowed


def world_types(tree):
    """Classes derived, directly or not, from World."""
    bases = {}
    for path, text in tree.texts.items():
        for match in CLASS.finditer(strip(text, strings=True)):
            listed = match.group(2)
            while re.search(r"<[^<>]*>", listed):  # template arguments hold commas
                listed = re.sub(r"<[^<>]*>", "", listed)
            for base in listed.split(","):
                words = re.findall(r"\w+", base)  # `public runtime::World`: World
                if words:
                    bases.setdefault(match.group(1), set()).add(words[-1])
    worlds, grew = set(), True
    while grew:
        found = {c for c, b in bases.items() if b & (worlds | {"World"})}
        grew = not found <= worlds
        worlds |= found
    return worlds


def check(tree):
    """Problems found (empty: the tree keeps its layers) and the folder graph."""
    problems = list(tree.problems)

    files = {path: {target for _, target, _ in edges} for path, edges in tree.edges.items()}
    for cycle in find_cycles(files):
        problems.append("include cycle between files: " + " -> ".join(cycle))

    folders = {}  # folder -> {folder: (count, an example include)}
    for path, edges in sorted(tree.edges.items()):
        for line, target, _ in edges:
            a, b = folder_of(path), folder_of(target)
            if a == b:
                continue
            count, example = folders.setdefault(a, {}).get(b, (0, f"{path}:{line} includes {target}"))
            folders[a][b] = (count + 1, example)
    for cycle in find_cycles({a: set(bs) for a, bs in folders.items()}):
        steps = "; ".join(folders[a][b][1] for a, b in zip(cycle, cycle[1:]))
        problems.append(f"include cycle between folders: {' -> '.join(cycle)} ({steps})")

    for path, edges in sorted(tree.edges.items()):
        folder = folder_of(path)
        allowed = allowed_folders(folder)
        for line, target, quoted in edges:
            other = folder_of(target)
            if other != folder and other not in allowed:
                may = f"only {', '.join(sorted(allowed))}" if allowed else "no other folder"
                problems.append(f"{path}:{line} includes {target}: {folder}/ may include {may}")
            for private, instead in PRIVATE.get(folder, []):
                if target.startswith(private):
                    problems.append(f"{path}:{line} includes {target}: {folder}/ {instead}, "
                                    f"not {private}")
            if folder == "include" and quoted:
                problems.append(f"{path}:{line} includes \"{target}\": a public header includes "
                                "only <marie/...> and standard headers")
        if folder == "include":
            for line, header in tree.system[path]:
                if header not in STANDARD_HEADERS:
                    problems.append(f"{path}:{line} includes <{header}>: a public header includes "
                                    "only <marie/...> and standard headers")

    # runtime/ and what it includes, followed through the tree.
    reached = {p: [p] for p in tree.texts if folder_of(p) == "runtime"}
    pending = sorted(reached)
    while pending:
        path = pending.pop()
        for _, target, _ in tree.edges[path]:
            if target not in reached:
                reached[target] = reached[path] + [target]
                pending.append(target)
    for path, chain in sorted(reached.items()):
        for line, header in tree.system[path]:
            for pattern, what in RUNTIME_FORBIDDEN:
                if pattern.match(header):
                    via = f" (reached by {' -> '.join(chain)})" if len(chain) > 1 else ""
                    problems.append(f"{path}:{line} includes <{header}>, {what}: the runtime "
                                    f"must build without it{via}")

    concrete = world_types(tree)
    for path, text in sorted(tree.texts.items()):
        if folder_of(path) == "worlds":
            continue
        code = strip(text, strings=True)
        for match in CAST.finditer(code):
            if match.group(2) in concrete:
                problems.append(f"{path}:{line_of(code, match.start())}: dynamic_cast to the "
                                f"concrete world `{match.group(1)}{match.group(2)}`; ask "
                                "World::observable() instead")
    return problems, folders


# Small trees, each with one fault, and what the checks must say of it: one
# problem per line given, and nothing more.
PLANTED = {
    "a cycle between files": ({
        "runtime/a.hpp": '#include "runtime/b.hpp"\n',
        "runtime/b.hpp": '#include "runtime/c.hpp"\n',
        "runtime/c.hpp": '#include "runtime/a.hpp"\n',
    }, ["include cycle between files: runtime/a.hpp -> runtime/b.hpp -> runtime/c.hpp -> "
        "runtime/a.hpp"]),
    "a cycle between folders": ({
        "driver/a.hpp": '#include "lsp/b.hpp"\n',
        "lsp/b.hpp": '// #include "driver/a.hpp" in a comment is no include\n'
                     '#include "driver/c.hpp"\n',
        "driver/c.hpp": "",
    }, ["include cycle between folders: driver -> lsp -> driver (driver/a.hpp:1 includes "
        "lsp/b.hpp; lsp/b.hpp:2 includes driver/c.hpp)",
        "lsp/b.hpp:2 includes driver/c.hpp: lsp/ may include only"]),
    "a layer reaching up": ({
        "runtime/r.hpp": '#include "worlds/w.hpp"\n',
        "worlds/w.hpp": "",
    }, ["runtime/r.hpp:1 includes worlds/w.hpp: runtime/ may include only diagnostics, include, "
        "ir"]),
    "a study reaching into the hallway": ({
        "study/s.cpp": '#include <vector>\n#include "worlds/hallway/map.hpp"\n',
        "worlds/hallway/map.hpp": "",
    }, ["study/s.cpp:2 includes worlds/hallway/map.hpp: study/ sees the hallway world"]),
    "a public header with an internal include": ({
        "include/marie/p.hpp": '#include <string>\n#include "ir/ir.hpp"\n',
        "ir/ir.hpp": "",
    }, ["include/marie/p.hpp:2 includes ir/ir.hpp: include/ may include no other folder",
        'include/marie/p.hpp:2 includes "ir/ir.hpp": a public header includes only']),
    "a public header with a third-party include": ({
        "include/marie/p.hpp": "#include <marie/q.hpp>\n#include <fmt/format.h>\n",
        "include/marie/q.hpp.in": "",
    }, ["include/marie/p.hpp:2 includes <fmt/format.h>: a public header includes only"]),
    "Eigen reached from the runtime": ({
        "runtime/r.cpp": '#include "ir/geometry.hpp"\n',
        "ir/geometry.hpp": "#include <Eigen/Core>\n",
    }, ["ir/geometry.hpp:1 includes <Eigen/Core>, Eigen: the runtime must build without it "
        "(reached by runtime/r.cpp -> ir/geometry.hpp)"]),
    "a socket in the runtime": ({
        "runtime/r.cpp": "#include <netinet/in.h>\n",
    }, ["runtime/r.cpp:1 includes <netinet/in.h>, a socket header"]),
    "a cast to a concrete world": ({
        "worlds/sim.hpp": "class Sim final : public runtime::World {};\n"
                          "struct Sub : Other, public Sim {};\n",
        "study/s.cpp": 'const char* text = "dynamic_cast<Sim*>";\n'
                       "auto* s = dynamic_cast<const worlds::Sub*>(w);\n",
    }, ["study/s.cpp:2: dynamic_cast to the concrete world `worlds::Sub`"]),
    "an include of no file": ({
        "driver/d.cpp": '#include "driver/gone.hpp"\n',
    }, ['driver/d.cpp:1: `#include "driver/gone.hpp"` names no source file']),
}


def self_test():
    """What the checks got wrong on the planted trees."""
    failures = []
    for what, (files, expected) in PLANTED.items():
        with tempfile.TemporaryDirectory() as root:
            for path, text in files.items():
                os.makedirs(os.path.join(root, os.path.dirname(path)), exist_ok=True)
                with open(os.path.join(root, path), "w", encoding="utf-8") as f:
                    f.write(text)
            problems, _ = check(Tree(root))
        found = len(problems) == len(expected) and all(
            any(e in p for p in problems) for e in expected)
        if not found:
            failures.append(f"{what}: expected {expected}, found {problems}")
    return failures


def print_graph(folders):
    print("folder graph (A -> B: files of A include files of B, how many times):")
    for folder in FOLDERS:
        targets = folders.get(folder, {})
        listed = ", ".join(f"{b} ({targets[b][0]})" for b in FOLDERS if b in targets)
        print(f"  {folder:<12} -> {listed or '-'}")


def main(argv):
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    if "--root" in argv:
        root = argv[argv.index("--root") + 1]
    failures = self_test()
    if failures:
        print("FAIL the checks miss planted faults:")
        for failure in failures:
            print("  " + failure)
        return 1
    print(f"PASS self-test: {len(PLANTED)} planted faults found")
    tree = Tree(root)
    problems, folders = check(tree)
    print_graph(folders)
    includes = sum(len(e) for e in tree.edges.values())
    if problems:
        print(f"FAIL {len(problems)} layering problems in {root}:")
        for problem in problems:
            print("  " + problem)
        return 1
    print(f"PASS {len(tree.texts)} files, {includes} includes of project files: no cycles, "
          "every layer includes only those below it")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
