//! The evaluation's file readers (results lines, run files).
