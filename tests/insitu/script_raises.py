# A legacy Catalyst script that raises when Catalyst first calls it, for the
# insitu_script_exception test: the run stops with exit code 2 on every rank, naming this file
# and line 12, with one traceback and no second one from ParaView's own code.


def RequestDataDescription(datadescription):
    datadescription.GetInputDescriptionByName("particles").AllFieldsOn()
    datadescription.GetInputDescriptionByName("particles").GenerateMeshOn()


def DoCoProcessing(datadescription):
    raise ValueError("the pipeline cannot go on")  # line 12
