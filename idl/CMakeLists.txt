# IDL types and their fastddsgen-generated code join here with issue 4.
