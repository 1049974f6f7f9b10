"""Tests of ivrkit.grading.course and the grade command on a small class, end to end.

The course is the solutions': what each notebook is worth, which are options. A class of four
listed students is graded once on a toy course (copies of the toy notebook: two required, two
options) from files named as learning platforms name them: one complete student, one without
04 and without an option, one with two options, one who handed in nothing; and two files kept
apart (no id, an id not on the list). Then what the command checks before any kernel starts,
and marks merged onto that grading without running a kernel.
"""

import csv
import io
import json
import re
import shutil
import sys
from pathlib import Path

import nbformat
import pytest

from ivrkit import coursework
from ivrkit.coursework import TestResult as Result
from ivrkit.grading.course import course_totals, read_course, students_text
from ivrkit.grading.report import NotebookGrade

sys.path.insert(0, str(Path(__file__).parent))
from test_grading import SOLVED, TOY_SOLUTIONS, _build, _student_notebook  # noqa: E402
from test_merge import _grade  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
SOLUTIONS = ROOT / "solutions"
CLASS = ("s1000001", "s1000002", "s1000003", "s1000004")


def _rows(path):
    return {row["student"]: row for row in csv.DictReader(Path(path).open())}


# --- the real course, read from the solutions ----------------------------------------------------

def test_the_real_course_is_40_required_marks_and_a_10_mark_option():
    course = read_course(SOLUTIONS)
    assert [n.name[:2] for n in course.required] == ["01", "02", "03", "04", "05", "06"]
    assert [n.name[:2] for n in course.options] == ["07", "08", "09"]
    assert (course.required_max, course.option_max, course.total_max) == (40, 10, 50)


def _handed(course, student, points):
    """``student``'s grades: ``{notebook number: share of its tests passed}``."""
    grades = []
    for notebook in course.notebooks:
        share = points.get(notebook.name[:2])
        if share is not None:
            tests = tuple(Result(gid, share * most, most, share == 1, "")
                          for gid, most in notebook.tests)
            grades.append(NotebookGrade(f"{student}_{notebook.name}.ipynb", notebook.name, tests,
                                        option=notebook.option, student_id=student))
    return grades


def test_every_student_of_the_real_course_is_counted_out_of_50():
    course = read_course(SOLUTIONS)
    everything = {f"0{n}": 1.0 for n in range(1, 8)}
    without_04 = {"01": 1.0, "02": 1.0, "03": 1.0, "05": 0.5, "06": 1.0}
    two_options = {**everything, "07": 0.5, "08": 1.0}
    grades = [*_handed(course, "s1", everything), *_handed(course, "s2", without_04),
              *_handed(course, "s3", two_options)]
    rows = {row["student"]: row for row in csv.DictReader(io.StringIO(students_text(
        grades, course, ["s1", "s2", "s3", "s4"])))}
    assert {row["total_max"] for row in rows.values()} == {"50"}, rows
    tests_of = {n.name[:2]: sum(p for _, p in n.tests) for n in course.notebooks}
    assert float(rows["s1"]["total"]) == sum(tests_of[f"0{n}"] for n in range(1, 8))
    s2 = rows["s2"]
    assert float(s2["total"]) == sum(tests_of[n] * share for n, share in without_04.items())
    assert s2["04_target_detection"] == "" and s2["best_option"] == "none handed in"
    assert s2["missing"] == ("04_target_detection; an option (07_null_space_control or "
                             "08_joint1_moving or 09_black_joints)"), s2["missing"]
    assert rows["s3"]["best_option"] == "08_joint1_moving"
    assert float(rows["s3"]["option_points"]) == tests_of["08"]
    assert (rows["s4"]["total"], rows["s4"]["total_max"], rows["s4"]["required"]) == (
        "0", "50", "0")


def test_wrong_solutions_are_named():
    with pytest.raises(ValueError, match=r"no solution regions .* released student notebooks"):
        read_course(ROOT / "notebooks")
    with pytest.raises(ValueError, match=r"got '.*docs': it holds no \.ipynb files"):
        read_course(ROOT / "docs")


# --- a small class, graded end to end ------------------------------------------------------

TOY_COURSE = {"01_toy": False, "04_toy": False, "07_toy": True, "08_toy": True}
PARTIAL = {"double": SOLVED["double"]}  # 2 of the 6 test points


def _toy_solutions(folder):
    toy = nbformat.read(TOY_SOLUTIONS / "01_toy.ipynb", as_version=4)
    folder.mkdir()
    for name, option in TOY_COURSE.items():
        nb = nbformat.from_dict(toy)
        nb.metadata["ivrkit"] = {"option": option}
        nbformat.write(nb, folder / f"{name}.ipynb")
    return folder


def _toy_submission(path, answers):
    path.parent.mkdir(parents=True, exist_ok=True)
    nbformat.write(_build(_student_notebook(), answers, {}), path)
    return path


# file name (as a platform gives it) -> (student it is, its answers)
HANDED_IN = {
    "downloads/Coursework_s1000001_attempt_2027-03-01-12-00-00_01_toy.ipynb": ("s1000001", SOLVED),
    "downloads/lee_s1000001_123456_7890_04_toy.ipynb": ("s1000001", PARTIAL),
    "submitted/s1000001/ps1/07_toy.ipynb": ("s1000001", SOLVED),
    "downloads/Ann Lee_4242_assignsubmission_file_S1000002_01_toy.ipynb": ("s1000002", PARTIAL),
    "downloads/s1000003_01_toy.ipynb": ("s1000003", SOLVED),
    "downloads/s1000003_04_toy (1).ipynb": ("s1000003", SOLVED),
    "downloads/s1000003_07_toy.ipynb": ("s1000003", PARTIAL),
    "downloads/s1000003_08_toy.ipynb": ("s1000003", SOLVED),
    "odd/01_toy (1).ipynb": ("", SOLVED),  # no id: kept apart
    "downloads/s9999999_01_toy.ipynb": ("", SOLVED),  # not on the class list: kept apart
}


@pytest.fixture(scope="module")
def toy_class(tmp_path_factory):
    root = tmp_path_factory.mktemp("class")
    solutions = _toy_solutions(root / "solutions")
    paths = {name: _toy_submission(root / name, answers)
             for name, (_, answers) in HANDED_IN.items()}
    (root / "ids.txt").write_text("\n".join(CLASS) + "\n")
    (root / "marks.csv").write_text("student,notebook,grade_id,points,comment\n"
                                    's1000001,01,answer_why,2,"well argued"\n'
                                    "s1000003,08_toy,answer_why,1.5,\n")
    out = root / "grades" / "gradebook.csv"
    code, stdout, stderr = _grade(
        ["grade", *map(str, paths.values()), "--solutions", str(solutions), "--class-list",
         str(root / "ids.txt"), "--manual", str(root / "marks.csv"), "--out", str(out),
         "--json", "--timeout", "30", "--jobs", "2"])
    grades = {str(Path(item["submission"]).relative_to(root)): item
              for item in json.loads(stdout)}
    return {"root": root, "solutions": solutions, "paths": paths, "out": out, "code": code,
            "grades": grades, "stderr": stderr}


def _toy_max():
    toy = read_course(TOY_SOLUTIONS).notebooks[0]
    return toy.max_points, sum(points for _, points in toy.tests)


def test_each_file_is_graded_as_the_listed_id_its_name_holds(toy_class):
    for name, (student, _) in HANDED_IN.items():
        grade = toy_class["grades"][name]
        assert grade["student"] == student, (name, grade["student"], grade["flags"])
        assert grade["graded"] == bool(student), (name, grade["notes"])
    apart = toy_class["grades"]["downloads/s9999999_01_toy.ipynb"]
    assert apart["world"] == "" and "not on the class list" in " ".join(apart["flags"])
    assert "kept apart" in " ".join(toy_class["grades"]["odd/01_toy (1).ipynb"]["flags"])
    assert toy_class["code"] == 1, "two submissions kept apart, not graded: exit 1"


def test_the_gradebook_names_ids_only_and_has_the_flags(toy_class):
    rows = list(csv.DictReader(toy_class["out"].open()))
    assert {row["student"] for row in rows} == {"s1000001", "s1000002", "s1000003", ""}
    odd = next(row for row in rows if row["submission"].endswith("01_toy (1).ipynb"))
    assert "kept apart" in odd["flags"] and odd["student"] == ""
    feedback = {path.name for path in (toy_class["out"].parent / "feedback").iterdir()}
    assert not any("odd" in name or "s9999999" in name for name in feedback), (
        "a submission kept apart is no one's: it gets no feedback file")


def test_every_listed_student_is_counted_out_of_the_courses_maximum(toy_class):
    toy_max, tests_max = _toy_max()
    rows = _rows(toy_class["out"].parent / "students.csv")
    assert list(rows) == list(CLASS)
    assert {row["total_max"] for row in rows.values()} == {f"{3 * toy_max:g}"}
    complete, without, two, nothing = (rows[student] for student in CLASS)
    assert float(complete["total"]) == tests_max + 2 + tests_max / 3 + tests_max
    assert (complete["missing"], complete["best_option"]) == ("", "07_toy")
    assert float(without["total"]) == tests_max / 3
    assert without["missing"] == "04_toy; an option (07_toy or 08_toy)"
    assert without["best_option"] == "none handed in" and without["04_toy"] == ""
    assert (two["best_option"], float(two["option_points"])) == ("08_toy", tests_max + 1.5)
    assert (nothing["total"], nothing["missing"]) == (
        "0", "01_toy; 04_toy; an option (07_toy or 08_toy)")
    feedback = (toy_class["out"].parent / "feedback" / "s1000002.md").read_text()
    assert "04_toy | not handed in" in feedback and "none handed in" in feedback, feedback
    assert (toy_class["out"].parent / "feedback" / "s1000004.md").is_file()


@pytest.fixture
def no_kernel(monkeypatch):
    """Fail the test if any submission's kernel is started."""
    from ivrkit.grading import execute

    def refuse(*args, **kwargs):
        raise AssertionError("a kernel was started")

    monkeypatch.setattr(execute, "execute", refuse)


@pytest.mark.parametrize("marks, message", [
    ("s1000001,01,answer_whY,1,", r"01_toy has no written answer 'answer_whY'; its written "
                                  r"answers are answer_why"),
    ("s1000001,05,answer_why,1,", r"column notebook: no solution notebook is called '05'; the "
                                  r"notebooks are 01_toy, 04_toy, 07_toy, 08_toy"),
    ("s1000001,01_toy,answer_why,3,", r"answer_why is worth at most 2, got 3"),
    ("s1000002,04_toy,answer_why,1,", r"no submission of 04_toy by 's1000002' is graded "
                                      r"\(the students whose 04_toy is: s1000001, s1000003\)"),
    ("s7,01_toy,answer_why,1,", r"'s7' is not on the class list"),
])
def test_a_bad_marks_file_stops_before_any_kernel_and_writes_nothing(
        toy_class, tmp_path, no_kernel, marks, message):
    path = tmp_path / "marks.csv"
    path.write_text(f"student,notebook,grade_id,points,comment\n{marks}\n")
    out = tmp_path / "grades" / "gradebook.csv"
    code, _, stderr = _grade(["grade", *map(str, toy_class["paths"].values()), "--solutions",
                              str(toy_class["solutions"]), "--class-list",
                              str(toy_class["root"] / "ids.txt"), "--manual", str(path),
                              "--out", str(out)])
    assert code == 2 and not out.parent.exists(), stderr
    assert "row 2" in stderr and re.search(message, stderr), stderr


@pytest.mark.parametrize("solutions, message", [
    ("no/such/folder", "no such folder"),
    (str(ROOT / "notebooks"), "no solution regions"),
    (str(SOLUTIONS), "none of the 10 submissions matches a notebook in"),
])
def test_wrong_solutions_stop_before_any_kernel_and_write_nothing(
        toy_class, tmp_path, no_kernel, solutions, message):
    out = tmp_path / "grades" / "gradebook.csv"
    code, _, stderr = _grade(["grade", *map(str, toy_class["paths"].values()), "--solutions",
                              solutions, "--out", str(out)])
    assert code == 2 and not out.parent.exists(), stderr
    assert message in stderr, stderr


def test_marks_merge_onto_the_last_grading_without_grading_again(toy_class, tmp_path,
                                                                 no_kernel):
    graded = toy_class["out"].parent
    folder = tmp_path / "grades"
    shutil.copytree(graded, folder)
    kept = json.loads((folder / "grades.json").read_text())
    assert all(answer["points"] is None for grade in kept["grades"]
               for answer in grade["answers"]), "grades.json keeps the grading as graded"
    # --merge of the kept grades with the same marks gives the same course totals
    merged = tmp_path / "merged" / "gradebook.csv"
    code, _, stderr = _grade(["grade", "--merge", str(folder / "grades.json"), "--solutions",
                              str(toy_class["solutions"]), "--class-list",
                              str(toy_class["root"] / "ids.txt"), "--manual",
                              str(toy_class["root"] / "marks.csv"), "--out", str(merged)])
    assert code == 1, stderr
    assert (merged.parent / "students.csv").read_text() == (graded / "students.csv").read_text()
    # with the submissions and the solutions gone, new marks still merge: nothing is regraded
    shutil.rmtree(toy_class["root"] / "downloads")
    shutil.move(toy_class["solutions"], tmp_path / "solutions-elsewhere")
    marks = tmp_path / "marks.csv"
    marks.write_text("student,notebook,grade_id,points,comment\n"
                     "s1000002,1,answer_why,0.5,see the formula\n")
    code, _, stderr = _grade(["grade", "--from", str(folder), "--manual", str(marks)])
    assert code == 1, stderr
    rows = _rows(folder / "students.csv")
    _, tests_max = _toy_max()
    assert float(rows["s1000002"]["total"]) == tests_max / 3 + 0.5
    assert float(rows["s1000001"]["total"]) == 2 * tests_max + tests_max / 3  # v1's marks gone
    assert "see the formula" in next(path.read_text() for path in (folder / "feedback").iterdir()
                                     if "S1000002" in path.name)
    assert json.loads((folder / "grades.json").read_text()) == kept
    code, _, stderr = _grade(["grade", "--from", str(folder), "--manual", str(marks).replace(
        "marks.csv", "nope.csv")])
    assert code == 2 and "nope.csv" in stderr


def test_a_real_class_list_student_with_nothing_handed_in_has_0_of_50(tmp_path):
    """One released notebook (it scores 0) for one listed student, nothing for the other."""
    path = tmp_path / "s1000001_01_sinusoidal_motion.ipynb"
    path.write_text(coursework.released_text(SOLUTIONS / "01_sinusoidal_motion.ipynb"))
    (tmp_path / "ids.txt").write_text("s1000001\ns1000002\n")
    out = tmp_path / "grades" / "gradebook.csv"
    code, _, stderr = _grade(["grade", str(path), "--class-list", str(tmp_path / "ids.txt"),
                              "--solutions", str(SOLUTIONS), "--out", str(out),
                              "--timeout", "300"])
    assert code == 0, stderr
    rows = _rows(out.parent / "students.csv")
    assert [(row["total"], row["total_max"]) for row in rows.values()] == [("0", "50")] * 2
    assert rows["s1000002"]["missing"].startswith("01_sinusoidal_motion; 02_reconstruction")
    assert rows["s1000001"]["01_sinusoidal_motion"] == "0"


def test_course_totals_count_grades_with_an_id_only():
    course = read_course(TOY_SOLUTIONS)
    test = Result("t", 1.0, 1.0, True, "")
    grades = [NotebookGrade("odd/01_toy.ipynb", "01_toy", (test,))]
    assert course_totals(grades, course) == []
