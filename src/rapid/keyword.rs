//! The few RAPID keywords the rewriter acts on, recognised case-insensitively with one
//! length dispatch (pass-through text is mostly names that are none of them).

/// A keyword that matters to the rewriter.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Kw {
    /// `MoveAbsJ`.
    MoveAbsJ,
    /// `LOCAL` or `TASK`: may start a declaration.
    Scope,
    /// `CONST`, `VAR` or `PERS`: starts a declaration.
    Storage,
    /// `jointtarget`.
    JointTarget,
    /// `PROC`, `FUNC` or `TRAP`.
    Routine,
    /// `ENDPROC`, `ENDFUNC` or `ENDTRAP`.
    EndRoutine,
    /// `ENDMODULE`.
    EndModule,
}

/// The keyword `w` is, if any.
pub(crate) fn keyword(w: &[u8]) -> Option<Kw> {
    let is = |k: &[u8]| w.eq_ignore_ascii_case(k);
    match w.len() {
        3 if is(b"var") => Some(Kw::Storage),
        4 if is(b"pers") => Some(Kw::Storage),
        4 if is(b"task") => Some(Kw::Scope),
        4 if is(b"proc") || is(b"func") || is(b"trap") => Some(Kw::Routine),
        5 if is(b"const") => Some(Kw::Storage),
        5 if is(b"local") => Some(Kw::Scope),
        7 if is(b"endproc") || is(b"endfunc") || is(b"endtrap") => Some(Kw::EndRoutine),
        8 if is(b"moveabsj") => Some(Kw::MoveAbsJ),
        9 if is(b"endmodule") => Some(Kw::EndModule),
        11 if is(b"jointtarget") => Some(Kw::JointTarget),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keywords_in_any_case_and_nothing_else() {
        assert_eq!(keyword(b"MoveAbsj"), Some(Kw::MoveAbsJ));
        assert_eq!(keyword(b"JointTarget"), Some(Kw::JointTarget));
        assert_eq!(keyword(b"const"), Some(Kw::Storage));
        assert_eq!(keyword(b"Local"), Some(Kw::Scope));
        assert_eq!(keyword(b"ENDTRAP"), Some(Kw::EndRoutine));
        assert_eq!(keyword(b"MoveAbsJx"), None);
        assert_eq!(keyword(b"MoveJ"), None);
        assert_eq!(keyword(b"vars"), None);
    }
}
