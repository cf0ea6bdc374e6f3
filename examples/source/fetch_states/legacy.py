"""Python 2 code: smdl cannot parse it, so its classes are not checked."""


class Wave(object):
    def execute(self, userdata):
        print "waving"
        return "done"
