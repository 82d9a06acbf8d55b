//! FMU packaging: modelDescription.xml from the variable tables, GUIDs, and the .fmu archives.
//! (Being written; see issue 3.)
