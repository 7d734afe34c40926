# tests/docs: every command that README.md and docs/*.md show, run as printed (tests/docs/README.md):
# each page in a network namespace of its own (loopback only) over an overlay of the tree, as root
# (it reports "not run", exit 77, when not root). doc_rules.py lists what is not run and why, and
# the short-duration substitutions. test_doc_commands.py tests the runner itself on pages of its own.
find_program(KUDAKU_PYTHON3 python3 REQUIRED)
# Three tests, so ctest runs them side by side (each page has a network namespace of its own):
# README.md (the demos, about 110 s), docs/recording.md (about 120 s) and every other page. COST
# starts them first on a fresh clone (no timing data yet), beside the short unit tests, instead of
# last after the serial ones.
set(doc_commands ${KUDAKU_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/doc_commands.py
    --source ${PROJECT_SOURCE_DIR} --build ${PROJECT_BINARY_DIR})
add_test(NAME DocCommands.TheReadmesCommandsRunAsPrinted COMMAND ${doc_commands} --only README.md)
add_test(NAME DocCommands.TheRecordingPagesCommandsRunAsPrinted
         COMMAND ${doc_commands} --only docs/recording.md)
add_test(NAME DocCommands.EveryOtherPagesCommandsRunAsPrinted
         COMMAND ${doc_commands} --except README.md --except docs/recording.md)
set_tests_properties(DocCommands.TheReadmesCommandsRunAsPrinted
                     DocCommands.TheRecordingPagesCommandsRunAsPrinted
                     DocCommands.EveryOtherPagesCommandsRunAsPrinted
                     PROPERTIES TIMEOUT 900 SKIP_RETURN_CODE 77 COST 1000)
add_test(NAME DocCommands.TheRunnerFindsRunsAndReportsCommands
         COMMAND ${KUDAKU_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/test_doc_commands.py)
set_tests_properties(DocCommands.TheRunnerFindsRunsAndReportsCommands PROPERTIES TIMEOUT 300)
