name: escape
