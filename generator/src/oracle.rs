//! The online oracle: solves the CFTOC (or raw mpQP) at one parameter with clarabel, straight from
//! the validated problem, independent of condensing and of the artifact. Owned by the
//! oracle/verify/CLI work item.
