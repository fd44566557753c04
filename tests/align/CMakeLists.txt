# test_align: the phone table, lexicon files, bad recordings and `mofrag label` end to end.
# test_align_accuracy: phone boundaries on Festival speech with known timing, two voices, and
# flagging of wrong-sentence takes (labelled `slow`: Festival and PocketSphinx under the
# sanitizers take minutes; about 30 s in release).
mofrag_test(test_align SOURCES test_label.cpp LIBS mofrag::align mofrag::replay mofrag::tts nlohmann_json::nlohmann_json)
mofrag_test(test_align_accuracy SOURCES test_accuracy.cpp LIBS mofrag::align LABELS slow)
