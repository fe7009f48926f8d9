//! Stage 1: source text -> spanned AST. The only module that knows the pest grammar.
