"""Tests of ivrkit.grading.manual: written answers pending, marks merged, bad marks refused."""

import csv
import io
from pathlib import Path

import nbformat
import pytest

from ivrkit import coursework
from ivrkit.__main__ import main
from ivrkit.coursework import TestResult as Result
from ivrkit.grading.manual import ManualMark, apply_marks, manual_answers, read_marks
from ivrkit.grading.report import NotebookGrade, feedback_text, gradebook_text

ROOT = Path(__file__).resolve().parents[2]
TOY_SOLUTIONS = ROOT / "tests" / "fixtures" / "solutions"


def grades():
    test = Result("test_a", 1.0, 1.0, True, "passed")
    return [NotebookGrade(f"class/{student}_01_toy.ipynb", "01_toy", (test,),
                          answers=(ManualMark("answer_why", 2.0), ManualMark("answer_how", 3.0)),
                          student_id=student)
            for student in ("s1", "s2")]


def marks_file(tmp_path, rows, header="student,notebook,grade_id,points,comment"):
    path = tmp_path / "marks.csv"
    path.write_text("\n".join([header, *rows]) + "\n", encoding="utf-8")
    return path


def test_the_toy_solution_has_one_pending_written_answer():
    solution = coursework.read_notebook(TOY_SOLUTIONS / "01_toy.ipynb")
    assert manual_answers(solution) == (ManualMark("answer_why", 2.0),)


def test_marks_are_merged_and_totals_add_up(tmp_path):
    path = marks_file(tmp_path, ['s1,01_toy,answer_why,1.5,"clear, but no formula"',
                                 "s1,01_toy,answer_how,3,"])
    merged = apply_marks(grades(), path)
    s1, s2 = merged
    assert (s1.manual_score, s1.pending, s1.total, s1.total_max) == (4.5, 0, 5.5, 6.0)
    assert (s2.manual_score, s2.pending, s2.total) == (0.0, 2, 1.0)
    rows = list(csv.DictReader(io.StringIO(gradebook_text(merged))))
    assert rows[0]["01_toy:answer_why"] == "1.5" and rows[1]["01_toy:answer_why"] == "pending"
    assert (rows[0]["score"], rows[0]["total"], rows[1]["total"]) == ("1", "5.5", "1")
    text = feedback_text(s1)
    assert "| `answer_why` | 1.5 / 2 | clear, but no formula |" in text, text
    assert "not marked yet" in feedback_text(s2)


@pytest.mark.parametrize("rows, match", [
    (["s1,01_toy,answer_why,lots,"], r"row 3, column points: must be a number >= 0, got 'lots'"),
    (["s1,01_toy,answer_why,-1,"], r"row 3, column points: must be a number >= 0, got '-1'"),
    (["s1,01_toy,answer_why,1,", "s1,01_toy,answer_why,2,"], r"row 4: .* marked twice \(also in row 3\)"),
    (["s1,01_toy,,1,"], r"row 3, column grade_id: must not be empty"),
    (["s9,01_toy,answer_why,1,"], r"row 3: no graded submission has student 's9'"),
    (["s1,01_toy,answer_why,2.5,"], r"row 3, column points: answer_why is worth at most 2"),
])
def test_bad_rows_are_named_and_nothing_is_merged(tmp_path, rows, match):
    before = grades()
    with pytest.raises(ValueError, match=match):
        apply_marks(before, marks_file(tmp_path, ["s1,01_toy,answer_how,1,fine", *rows]))
    assert all(answer.pending for grade in before for answer in grade.answers)


def test_a_missing_column_is_named(tmp_path):
    with pytest.raises(ValueError, match=r"must have the columns .* missing points, comment"):
        read_marks(marks_file(tmp_path, [], header="student,notebook,grade_id"))


def test_grade_command_merges_marks_into_the_gradebook(tmp_path, capsys):
    solution = nbformat.read(TOY_SOLUTIONS / "01_toy.ipynb", as_version=4)
    submission = tmp_path / "s7_01_toy.ipynb"
    nbformat.write(solution, submission)
    out = tmp_path / "grades" / "gradebook.csv"
    bad = marks_file(tmp_path, ["s7,01_toy,answer_why,x,"])
    assert main(["grade", str(submission), "--solutions", str(TOY_SOLUTIONS), "--out", str(out),
                 "--manual", str(bad)]) == 2
    assert not out.exists(), "a bad marks file must stop the run before anything is written"
    assert "row 2, column points" in capsys.readouterr().err
    good = marks_file(tmp_path, ["s7,01_toy,answer_why,2,well argued"])
    assert main(["grade", str(submission), "--solutions", str(TOY_SOLUTIONS), "--out", str(out),
                 "--manual", str(good), "--timeout", "30"]) == 0
    row = next(csv.DictReader(out.open()))
    assert (row["student"], row["01_toy:answer_why"], row["score"], row["total"],
            row["total_max"]) == ("s7", "2", "6", "8", "8"), row
    feedback = (out.parent / "feedback" / "s7_01_toy.md").read_text()
    assert "well argued" in feedback
    student = next(csv.DictReader((out.parent / "students.csv").open()))
    assert (student["student"], student["01_toy"], student["total"]) == ("s7", "8", "8"), student


def test_the_course_total_counts_the_best_option():
    def grade(student, notebook, points):
        test = Result("t", points, 10.0, points == 10.0, "")
        return NotebookGrade(f"{student}_{notebook}.ipynb", notebook, (test,), student_id=student)

    from ivrkit.grading.course import Course, CourseNotebook, students_text

    course = Course((CourseNotebook("01_a", False, (("t", 10.0),)),
                     *(CourseNotebook(name, True, (("t", 10.0),))
                       for name in ("07_x", "08_y", "09_z"))))
    grades = [grade("s1", "01_a", 10.0), grade("s1", "07_x", 3.0),
              grade("s1", "08_y", 7.0), grade("s2", "01_a", 5.0),
              grade("s2", "09_z", 10.0)]
    rows = {row["student"]: row for row in csv.DictReader(io.StringIO(students_text(grades,
                                                                                   course)))}
    assert (rows["s1"]["best_option"], rows["s1"]["total"], rows["s1"]["total_max"]) == (
        "08_y", "17", "20")
    assert (rows["s2"]["best_option"], rows["s2"]["total"], rows["s2"]["07_x"]) == (
        "09_z", "15", "")
