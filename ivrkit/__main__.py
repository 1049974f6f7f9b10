"""The ``ivrkit`` command line: ``python -m ivrkit COMMAND ...``.

Commands (each lives in its own module, imported only when it runs):

- ``release SOLUTIONS NOTEBOOKS``: write the student notebooks from the instructor's solutions;
- ``grade SUBMISSION.ipynb ...``: grade submissions against the solutions' tests;
- ``gradescope SOLUTIONS --out autograder.zip``: the grader as a Gradescope autograder;
- ``templates``: render the template images for target detection into ``templates/``;
- ``bench``: measure accuracy and speed on this machine;
- ``refresh NOTEBOOK ...``: store the reference outputs that nbval checks;
- ``doctor``: check this installation (what a teaching assistant asks a stuck student to run).
"""

import argparse
import importlib
import importlib.util
import sys

# command -> (module, one-line help). Each module has add_arguments(parser) and run(args) -> int.
COMMANDS = {
    "release": ("ivrkit.coursework.release", "write student notebooks from the solution notebooks"),
    "grade": ("ivrkit.grading.command", "grade submissions against the solution notebooks' tests"),
    "gradescope": ("ivrkit.grading.gradescope",
                   "write a Gradescope autograder zip, or grade one upload as it runs there"),
    "templates": ("ivrkit.templates", "render the template images for target detection"),
    "bench": ("ivrkit.bench.cli", "measure accuracy and speed on this machine"),
    "refresh": ("ivrkit.coursework.refresh", "store the outputs nbval checks in solution notebooks"),
    "doctor": ("ivrkit.doctor", "check this installation: what a stuck student runs first"),
}


def available(name):
    """Whether command ``name``'s module is installed (the student kit has only the student
    side: ``grade`` and ``bench`` are the instructors').

    >>> available("doctor")
    True
    """
    return importlib.util.find_spec(COMMANDS[name][0]) is not None


def build_parser(modules=None):
    """Return the argument parser, with one sub-command per installed entry of ``COMMANDS``."""
    parser = argparse.ArgumentParser(prog="ivrkit", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, (module_name, help_text) in COMMANDS.items():
        if (modules is not None and name not in modules) or not available(name):
            continue
        module = importlib.import_module(module_name)
        module.add_arguments(sub.add_parser(name, help=help_text, description=help_text))
    return parser


def main(argv=None):
    """Run one ivrkit command and return its exit code."""
    argv = sys.argv[1:] if argv is None else list(argv)
    chosen = [argv[0]] if argv and argv[0] in COMMANDS else None
    if chosen and not available(chosen[0]):
        print(f"ivrkit {chosen[0]}: not in the student kit (an instructors' command; run it in "
              f"the repository's install)", file=sys.stderr)
        return 1
    args = build_parser(chosen).parse_args(argv)
    module = importlib.import_module(COMMANDS[args.command][0])
    return module.run(args)


if __name__ == "__main__":
    sys.exit(main())
