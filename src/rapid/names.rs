//! The `jointtarget` names declared so far in the stream, by scope (module or routine), and
//! what the stream has done with them since: used by a MoveAbsJ, assigned at run time.
//! RAPID names are case-insensitive; keys are lowercase.

use std::collections::HashMap;

/// How a name was declared.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Storage {
    /// `CONST`.
    Const,
    /// `VAR`.
    Var,
    /// `PERS`.
    Pers,
    /// A routine parameter of type `jointtarget`.
    Param,
}

/// One declared `jointtarget` name.
#[derive(Clone, Debug)]
pub(crate) struct Entry {
    /// The name as first written, for messages.
    pub display: String,
    /// How it was declared.
    pub storage: Storage,
    /// Whether it was declared with a literal value (which the rewrite compensated).
    pub literal: bool,
    /// Number of array dimensions (0 for a single target).
    pub dims: usize,
    /// `LOCAL` at module level: forgotten at `ENDMODULE`.
    pub module_local: bool,
    /// Line of the declaration.
    pub decl_line: u64,
    /// Line of the first run-time assignment seen, if any.
    pub assigned_line: Option<u64>,
    /// Line of the first MoveAbsJ that used it as compensated, if any.
    pub used_line: Option<u64>,
}

/// The declared names of the module level and of the routine being read.
#[derive(Debug, Default)]
pub(crate) struct Names {
    /// Names declared outside routines (kept across modules unless `LOCAL`).
    module: HashMap<Vec<u8>, Entry>,
    /// Names declared in the current routine, and its parameters.
    routine: HashMap<Vec<u8>, Entry>,
    /// Whether a `PROC`/`FUNC`/`TRAP` is open.
    in_routine: bool,
    /// Reused buffer for lowercase keys.
    scratch: Vec<u8>,
}

impl Names {
    /// The entry for `name` (routine scope first), if declared.
    pub fn get_mut(&mut self, name: &[u8]) -> Option<&mut Entry> {
        self.scratch.clear();
        self.scratch
            .extend(name.iter().map(|c| c.to_ascii_lowercase()));
        if let Some(e) = self.routine.get_mut(self.scratch.as_slice()) {
            return Some(e);
        }
        self.module.get_mut(self.scratch.as_slice())
    }

    /// Declares `name` in the current scope (a redeclaration replaces the entry).
    pub fn declare(&mut self, name: &[u8], entry: Entry) {
        self.insert(Names::key(name), entry);
    }

    /// The table's key for `name` (names are case-insensitive).
    pub fn key(name: &[u8]) -> Vec<u8> {
        name.iter().map(|c| c.to_ascii_lowercase()).collect()
    }

    /// Declares the name whose [`Names::key`] is `key` in the current scope.
    pub fn insert(&mut self, key: Vec<u8>, entry: Entry) {
        if self.in_routine {
            self.routine.insert(key, entry);
        } else {
            self.module.insert(key, entry);
        }
    }

    /// Whether a routine is open.
    pub fn in_routine(&self) -> bool {
        self.in_routine
    }

    /// `PROC`, `FUNC` or `TRAP`: a new routine scope.
    pub fn enter_routine(&mut self) {
        self.routine.clear();
        self.in_routine = true;
    }

    /// `ENDPROC`, `ENDFUNC` or `ENDTRAP`: the routine's names are gone.
    pub fn leave_routine(&mut self) {
        self.routine.clear();
        self.in_routine = false;
    }

    /// `ENDMODULE`: the module's `LOCAL` names are gone.
    pub fn end_module(&mut self) {
        self.leave_routine();
        self.module.retain(|_, e| !e.module_local);
    }
}
