"""The paper's scenario end to end: the demo supervisor starting the simulator, both controllers
and the recorder, then the report; the process helpers it and the tests use.
"""
