# nbgrader_config.py: an nbgrader course of ivrkit's solution notebooks (nbgrader 0.9.6).
# Put it in the course folder (beside source/); tests/coursework/test_nbgrader_course.py runs a
# course with this very file and checks that nbgrader loads it without a warning.
# Students and assignments go in nbgrader's database, not here (nbgrader 0.9 refuses the old
# CourseDirectory.db_students / db_assignments options):
#     nbgrader db assignment add coursework
#     nbgrader db student add s1234567        # or: nbgrader db student import students.csv
c = get_config()
c.CourseDirectory.course_id = "ivr"
# Seconds per cell: the figure cells run the simulator (nbgrader's default, 30 s, is too short).
c.Execute.timeout = 600
