"""The admin's Accounts page: add accounts, reset passwords, disable accounts, in the browser."""
