# a pipeline file with nothing but comments

# and blank lines
