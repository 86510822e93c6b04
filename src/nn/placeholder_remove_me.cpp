// Temporary: lets the nn layer configure before its first source lands. Delete when src/nn has real files.
