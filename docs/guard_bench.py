"""Run from the repository: python docs/guard_bench.py OLD_calls.py ivrkit/grading/kernel/calls.py
(OLD_calls.py: git show 413bdfa:ivrkit/grading/kernel/calls.py).

Per-call overhead of the grader's watch, before and after (same process, interleaved).

A graded function (wrapped, its exercise listing real kit answers) calls a small Python
function N times; the watch runs on every call. Reported: ns per inner call, bare and watched,
and us per graded call of an empty function; the guard's set-up (answers' code and fingerprints).
"""
import statistics, sys, time, types
import ivrkit.vision, ivrkit.kinematics, ivrkit.control, ivrkit.vision.joint1

def load(path):
    ns = {"__name__": "kernel_calls"}
    exec(compile(open(path).read(), path, "exec"), ns)
    return ns

ANSWERS = ["ivrkit.vision.find_spheres", "ivrkit.vision.locate_spheres", "ivrkit.vision.joint_angles",
           "ivrkit.kinematics.jacobian", "ivrkit.control.pinv_controller",
           "ivrkit.vision.joint1.all_joint_angles", "ivrkit.vision.find_black_spheres"]

def host(ns):
    class Host(ns["StudentCalls"]):
        def __init__(self):
            self._ns, self._protected, self._cell_files, self._threads = {}, {}, {}, set()
            self._trace = (None, None)
            self._init_calls(["student"], [], {"student": ("ex", ANSWERS)})
        def _note(self, text, name=""): pass
        def _after_call(self, names): pass
    t = time.perf_counter(); h = Host(); return h, time.perf_counter() - t

def leaf(x):
    return x
def student(n):
    for _ in range(n):
        leaf(1)
def empty():
    pass

N = 100_000
def inner(f):
    t = time.perf_counter(); f(N); return (time.perf_counter() - t) / N * 1e9
def graded(f, n=20_000):
    t = time.perf_counter()
    for _ in range(n): f()
    return (time.perf_counter() - t) / n * 1e6

versions = {"before": load(sys.argv[1]), "after": load(sys.argv[2])}
hosts = {k: host(v) for k, v in versions.items()}
wrapped = {k: (h._wrap(student, "ex"), h._wrap(empty, "ex")) for k, (h, _) in hosts.items()}
results = {k: ([], []) for k in versions}; bare = []
for _ in range(9):
    bare.append(inner(student))
    for k in versions:
        results[k][0].append(inner(wrapped[k][0]))
        results[k][1].append(graded(wrapped[k][1]))
print(f"inner call bare {statistics.median(bare):.0f} ns")
for k, (i, g) in results.items():
    print(f"{k:6}: set-up {hosts[k][1] * 1e3:.1f} ms; inner call watched {statistics.median(i):.0f} ns; "
          f"one graded call {statistics.median(g):.2f} us")

# The cost of a code object's first sight (after: looked up by file, then by shape, fingerprinted
# only where the shape is an answer's): every function loaded here, once.
import gc
after = hosts["after"][0]
codes = [f.__code__ for f in gc.get_objects() if type(f) is types.FunctionType]
t = time.perf_counter()
recognised = sum(after._recognise(code) is not None for code in codes)
print(f"after : first sight of {len(codes)} code objects {(time.perf_counter() - t) / len(codes) * 1e6:.1f} us "
      f"each; {recognised} recognised as answers (their own, by file and name)")
