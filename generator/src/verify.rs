//! `tessera verify`: sampling the artifact against the oracle. Owned by the oracle/verify/CLI
//! work item.
