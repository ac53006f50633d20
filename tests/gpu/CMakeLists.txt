# owned by its workstream; filled in as the code lands
