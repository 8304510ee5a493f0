# A legacy Catalyst script with a syntax error, for the insitu_script_syntax_error test: the run
# stops with exit code 2 on every rank, naming this file and line 6 (not 7), with one traceback.
from paraview import coprocessing


def RequestDataDescription(datadescription) # line 6: the missing colon
    pass


def DoCoProcessing(datadescription):
    pass
