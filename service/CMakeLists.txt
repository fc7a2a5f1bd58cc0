# The service (rdesignd) joins here with issue 4.
